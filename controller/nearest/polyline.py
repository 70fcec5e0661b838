"""Point -> polyline: the exact nearest point of query points on a polyline -> ``Projection``.

:func:`nearest_segments` chooses the search: windowed (:mod:`~controller.nearest.window`) when
a parameter hint and a window are given, else global: the ordered walk for many points that
follow the polyline, the k-d tree otherwise (:mod:`~controller.nearest.index`).  Every search is
segment-exact; they differ only in time.
"""

from __future__ import annotations

import numpy as np

from controller.nearest.curve import Curve, Projection, as_points, readonly
from controller.nearest.index import WALK_MIN_POINTS, PolylineIndex, tree_search, walk_search
from controller.nearest.segments import DEFAULT_BUDGET_PAIRS, norm2
from controller.nearest.window import window_search

# points per pass when building the projection (the chunk's temporaries stay in cache)
_CHUNK_POINTS = 32_768


def project_to_polyline(points_mm: np.ndarray, reference: Curve | PolylineIndex, *,
                        s_hint_mm: np.ndarray | None = None, window_mm: float | None = None,
                        budget_pairs: int = DEFAULT_BUDGET_PAIRS,
                        segment_guess: np.ndarray | None = None) -> Projection:
    """Exact distance of points to a polyline (segment-exact).

    Parameters
    ----------
    points_mm : array_like, shape (N, 3)
        Query points, mm.
    reference : Curve or PolylineIndex
        The polyline (its ``evaluate`` is ignored here).  Pass a prebuilt index to reuse it.
    s_hint_mm : array_like, shape (N,), optional
        Expected curve parameter of each point, mm; with ``window_mm``, restricts the candidates
        to the segments within ``window_mm`` of it (in s).  Without it the whole polyline is
        searched.
    window_mm : float or array_like, shape (N,), optional
        Half-width of the search window in s, mm, for all points or per point (required with
        ``s_hint_mm``).
    budget_pairs : int
        Largest number of (point, candidate segment) pairs held at once (memory bound).
    segment_guess : array_like of int, shape (N,), optional
        Expected nearest segment of each point (global search only): a good guess for points
        in path order (:func:`segment_guess`) saves the ordered search its anchors.  Any values
        give the same, exact answer.

    Returns
    -------
    Projection
        Distances, feet and their s on the polyline, segments and their NC lines.
    """
    p = as_points(points_mm)
    curve = reference.curve if isinstance(reference, PolylineIndex) else reference
    seg, u = nearest_segments(p, reference, s_hint_mm, window_mm, budget_pairs, segment_guess)
    return polyline_projection(curve, p, seg, u)


def nearest_segments(p: np.ndarray, reference: Curve | PolylineIndex, s_hint_mm=None, window_mm=None,
                     budget_pairs: int = DEFAULT_BUDGET_PAIRS,
                     guess=None) -> tuple[np.ndarray, np.ndarray]:
    """Nearest segment (N,) and u (N,) of points p (N, 3) mm: windowed or global (the arguments
    of :func:`project_to_polyline`)."""
    curve = reference.curve if isinstance(reference, PolylineIndex) else reference
    if curve.n_segments == 0:
        raise ValueError("project_to_polyline: the reference needs at least 2 vertices")
    if (s_hint_mm is None) != (window_mm is None):
        raise ValueError("project_to_polyline: give both s_hint_mm and window_mm, or neither")
    gaps = isinstance(reference, PolylineIndex) and reference.segments is not None
    if s_hint_mm is not None:
        hint = np.asarray(s_hint_mm, dtype=float).reshape(-1)
        width = np.asarray(window_mm, dtype=float)
        if (hint.size != len(p) or width.ndim > 1 or width.size not in (1, len(p))
                or not np.all(width >= 0.0)):
            raise ValueError(f"s_hint_mm must have N = {len(p)} entries and window_mm must be one "
                             f"or N values >= 0")
        if gaps:
            raise ValueError("project_to_polyline: no windowed search on an index with gaps (segments)")
        return window_search(curve, p, hint, float(width) if width.ndim == 0 else width.reshape(-1),
                             budget_pairs)
    index = reference if isinstance(reference, PolylineIndex) else PolylineIndex.build(curve)
    if (len(p) >= WALK_MIN_POINTS and 4 * len(p) >= index.piece_segment.size
            and index.separation() is not None):
        if guess is not None:
            guess = np.asarray(guess).reshape(-1)
            if guess.size != len(p):
                raise ValueError(f"segment_guess must have N = {len(p)} entries, got {guess.size}")
        return walk_search(index, p, budget_pairs, guess)
    return tree_search(index, p, budget_pairs)


def polyline_projection(curve: Curve, p: np.ndarray, seg: np.ndarray, u: np.ndarray) -> Projection:
    """The :class:`Projection` of points p (N, 3) mm at parameter u (N,) of segments seg (N,)."""
    n = len(p)
    foot = np.empty((n, 3))
    dist = np.empty(n)
    s = np.empty(n)
    pos, s_v = curve.pos_mm, curve.s_mm
    for lo in range(0, n, _CHUNK_POINTS):
        sl = slice(lo, lo + _CHUNK_POINTS)
        sg, uu = seg[sl], u[sl]
        a = np.take(pos, sg, axis=0)
        f = foot[sl]
        np.add(a, uu[:, None] * (np.take(pos, sg + 1, axis=0) - a), out=f)
        dist[sl] = np.sqrt(norm2(p[sl] - f))
        s_a = np.take(s_v, sg)
        s[sl] = s_a + uu * (np.take(s_v, sg + 1) - s_a)
    return Projection(readonly(dist), readonly(s), readonly(seg), readonly(foot),
                      readonly(np.take(curve.segment_line, seg)))


def segment_guess(vertex_s_mm: np.ndarray, s_mm: np.ndarray) -> np.ndarray:
    """Guessed segment (N,) for points at ``s_mm`` (N,) on some curve, given where a polyline's
    vertices sit on that curve (``vertex_s_mm`` (M,), mostly increasing): segment i with
    vertex_s[i] <= s < vertex_s[i + 1].  The ``segment_guess`` of :func:`project_to_polyline`.

    (``np.interp`` on the vertex index: for sorted s it starts each search where the previous
    one ended; a guess needs no exact tie rule.)
    """
    vertex_s_mm = np.asarray(vertex_s_mm, dtype=float)
    where = np.interp(s_mm, vertex_s_mm, np.arange(vertex_s_mm.size, dtype=float))
    return np.clip(where.astype(np.int64), 0, max(vertex_s_mm.size - 2, 0))
