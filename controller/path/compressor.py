"""The 840D compressors COMPON / COMPCURV / COMPCAD: runs of short G1 blocks -> one smooth curve.

Sinumerik's compressor (DOMAIN.md §2) replaces consecutive short G1 blocks by polynomials
that stay within the axis tolerance MD33100 COMPRESS_POS_TOL of the programmed points.
vcnc models it as a least-squares B-spline fit of the run's points with knot insertion
until every programmed point is within the tolerance.

Runs (:func:`find_runs`)
    Consecutive G1 blocks (zero-length G1 blocks inside a run are kept in it) under one
    compressor mode, one feed and one tolerance.  A run breaks

    * at every block that is not an eligible G1: G0, G2/G3, splines, dwells, stops and
      machine functions, exact stops (G9, G60) — the builder's ``eligible`` mask;
    * at a block longer than ``max_block_length_mm`` (like MD20170
      COMPRESS_BLOCK_PATH_LIMIT: a long block is programmed geometry, not a CAM chord);
    * at a feed change and at a change of compressor mode or tolerance;
    * at a real corner: consecutive blocks whose directions turn by more than
      ``corner_angle_rad`` (like SD42470 CRIT_SPLINE_ANGLE) end one run and begin the
      next, so the corner stays a corner of the path.

    A run needs at least ``degree`` moving blocks (fewer points leave no free control
    point); shorter runs stay lines.
Fit (:func:`fit_run`), after Piegl & Tiller, *The NURBS Book* (2nd ed.), §9.4.1
    Least-squares curve approximation with fixed end points (their eq. 9.63–9.67): the
    points Q_0 … Q_m (start of the run, then each block's end) get chord-length
    parameters t_i (cumulative |Q_i − Q_{i−1}|, P&T eq. 9.5); the first and last control
    points are Q_0 and Q_m, so the curve begins and ends exactly where the run does; the
    inner control points minimise Σ|C(t_i) − Q_i|² (normal equations of the sparse
    collocation matrix, banded).  Knots: clamped on [0, L]; the spans where a point is
    farther than the tolerance from C(t_i) are split at the middle of their data
    (knot insertion where the residual is large, as Dierckx's FITPACK ``curfit`` does,
    Dierckx 1993 §5.2.2) and the fit is repeated, until every point is within the
    tolerance.  The distance tested is the Euclidean |C(t_i) − Q_i|: it bounds each
    axis' deviation (MD33100 is per axis) and the exact distance of Q_i from the curve.
    A run that cannot get within the tolerance (a span too short to split, or no full
    rank) is split at its worst point and each half is fitted again.
Continuity by mode (DOMAIN.md §2)
    COMPON: cubic, inner knots doubled (C1: tangent continuous), each span at most
    ``COMPON_MAX_BLOCKS`` blocks (the Siemens description: up to 10 blocks per
    polynomial).  COMPCURV: quintic, inner knots tripled (C2).  COMPCAD: cubic, simple
    knots (C2), any number of blocks.
End tangents (:func:`fit_points`, used by G642 over several blocks, :mod:`controller.path.blend`)
    Optionally the second and second-last control points lie on the lines through the end
    points along given directions (P_1 = Q_0 + λ0·d0, P_{n−1} = Q_m − λ1·d1, λ ≥ 0 unknowns
    of the same least-squares problem), so the curve leaves and arrives tangent to its
    neighbouring lines.  The compressor itself fits without them (its runs end at corners,
    other motion or a feed change, where vcnc's path has a joint anyway).
Ownership
    Block j of the run owns the curve from the parameter of its start point to that of its
    end point (:attr:`~controller.path.bsplines.SplineBuild.block_u`), so every point of
    the curve names the NC line it came from.

Not modelled: G642 rounding at the ends of a compressed curve (the blend rounds line–line
corners only: a corner kept by the compressor runs with the knee rule, as at any curve).

The curve is a :class:`~controller.path.piecewise.PiecewiseCurve` of kind "compressed"
(:data:`~controller.path.path.KIND_NAMES`); the builder places it like a BSPLINE curve.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline
from scipy import sparse
from scipy.sparse.linalg import MatrixRankWarning, spsolve

from controller.nc.blocks import Compressor
from controller.path.bsplines import SplineBuild
from controller.path.piecewise import PiecewiseCurve
from controller.path.settings import ZERO_LENGTH_MM, CompressorSettings

#: COMPON: at most this many blocks per polynomial (DOMAIN.md §2: "COMPON (≤10 G1 blocks → cubic)").
COMPON_MAX_BLOCKS = 10
#: (degree, multiplicity of inner knots) per mode: continuity C^(degree − multiplicity).
MODE_SPLINE = {Compressor.COMPON: (3, 2), Compressor.COMPCURV: (5, 3), Compressor.COMPCAD: (3, 1)}
#: A run is split at its worst point at most this deep (2^depth pieces): a guard against
#: pathological input, not a tuning knob (a fit that fails is split in halves each time).
MAX_SPLIT_DEPTH = 12


@dataclass(frozen=True, eq=False)
class CompressedRun:
    """Blocks ``first`` … ``last`` replaced by one curve.

    ``build.block_u[j]`` is where block ``first + j`` begins on ``build.curve``;
    ``max_deviation_mm`` is the largest |C(t_i) − Q_i| over the run's programmed points (an
    upper bound of each point's exact distance from the curve); ``tolerance_mm`` the one
    the fit kept.
    """

    first: int
    last: int
    mode: Compressor
    build: SplineBuild
    tolerance_mm: float
    max_deviation_mm: float


def compressor_active(blocks: Sequence) -> bool:
    """Whether any block runs with a compressor on (one pass over the shared Modal objects)."""
    off = Compressor.OFF
    return any(m.compressor is not off for m in {id(b.modal): b.modal for b in blocks}.values())


def find_runs(blocks: Sequence, eligible: np.ndarray, length_mm: np.ndarray,
              settings: CompressorSettings) -> list[tuple[int, int, Compressor, float]]:
    """The runs to compress: (first block, last block, mode, tolerance mm), in block order.

    Parameters
    ----------
    blocks : sequence of Block
    eligible : (B,) bool
        The G1 blocks the compressor may take (the builder's choice: G1 lines and
        zero-length G1 blocks without an exact stop).
    length_mm : (B,) float
        Each block's line length (0 for zero-length blocks).
    settings : CompressorSettings
    """
    off = Compressor.OFF
    short = eligible & (length_mm <= settings.max_block_length_mm)
    idx = np.flatnonzero(short)
    idx = idx[[blocks[i].modal.compressor is not off for i in idx.tolist()]] if idx.size else idx
    if idx.size == 0:
        return []
    keys = [(blocks[i].modal.compressor, blocks[i].feed_mm_s, _tolerance(blocks[i], settings))
            for i in idx.tolist()]
    cut = np.ones(idx.size, bool)  # a run begins at idx[p]
    cut[1:] = np.diff(idx) != 1
    cut[1:] |= [a != b for a, b in zip(keys[:-1], keys[1:])]
    starts = np.flatnonzero(cut)
    runs = []
    cos_corner = math.cos(settings.corner_angle_rad)
    for a, b in zip(starts.tolist(), np.append(starts[1:], idx.size).tolist()):
        first, last = int(idx[a]), int(idx[b - 1])
        mode, _, tol = keys[a]
        moving = [k for k in range(first, last + 1) if length_mm[k] > ZERO_LENGTH_MM]
        if len(moving) < 2:
            runs.append((first, last, mode, tol))
            continue
        d = np.array([np.subtract(blocks[k].end_mm, blocks[k].start_mm) for k in moving], float)
        d /= np.linalg.norm(d, axis=1)[:, None]
        corner = np.flatnonzero(np.einsum("ij,ij->i", d[:-1], d[1:]) < cos_corner)
        lo = first
        for c in corner.tolist():  # the corner is the end of moving[c]; zero blocks after it join the next run
            runs.append((lo, moving[c], mode, tol))
            lo = moving[c] + 1
        runs.append((lo, last, mode, tol))
    return runs


def _tolerance(block, settings: CompressorSettings) -> float:
    ctol = block.modal.contour_tolerance_mm
    return settings.pos_tol_mm if ctol is None or ctol <= 0 else float(ctol)


def compress_runs(blocks: Sequence, eligible: np.ndarray, length_mm: np.ndarray,
             settings: CompressorSettings) -> list[CompressedRun]:
    """The compressed runs of a program (block order); runs too short to fit stay lines."""
    out = []
    for first, last, mode, tol in find_runs(blocks, eligible, length_mm, settings):
        out += _compress_run(blocks, first, last, mode, tol, length_mm, 0)
    return out


def _compress_run(blocks, first: int, last: int, mode: Compressor, tol: float, length_mm, depth: int):
    degree, _ = MODE_SPLINE[mode]
    n_moving = int(np.count_nonzero(length_mm[first : last + 1] > ZERO_LENGTH_MM))
    if n_moving < degree:
        return []
    pts = np.array([blocks[first].start_mm] + [blocks[k].end_mm for k in range(first, last + 1)], float)
    fit = fit_run(pts, mode, tol)
    if fit is not None:
        curve, block_t, dev = fit
        build = SplineBuild(curve, block_t[:-1], np.zeros((0, 3)), np.zeros(0), np.zeros(0), degree)
        return [CompressedRun(first, last, mode, build, tol, dev)]
    if depth >= MAX_SPLIT_DEPTH or last == first:
        return []
    worst = first + max(0, min(last - first - 1, _worst_point(pts, mode, tol) - 1))
    return (_compress_run(blocks, first, worst, mode, tol, length_mm, depth + 1)
            + _compress_run(blocks, worst + 1, last, mode, tol, length_mm, depth + 1))


def _worst_point(pts: np.ndarray, mode: Compressor, tol: float) -> int:
    """The index of the point a failed run is split at: the one farthest from its chord."""
    a, b = pts[0], pts[-1]
    chord = b - a
    n = float(np.linalg.norm(chord))
    off = pts - a
    if n > 0:
        off = off - np.outer(off @ chord / n**2, chord)
    inner = np.linalg.norm(off, axis=1)[1:-1]
    return 1 + int(np.argmax(inner)) if inner.size else len(pts) // 2


def chord_parameters(pts: np.ndarray) -> np.ndarray:
    """Cumulative chord length of the points (m + 1,), mm: t_0 = 0, t_m = polyline length."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])


def fit_run(pts: np.ndarray, mode: Compressor, tol_mm: float,
            max_rounds: int = 64) -> tuple[PiecewiseCurve, np.ndarray, float] | None:
    """The least-squares B-spline of ``pts`` (m + 1, 3) within ``tol_mm``, or None.

    Returns the curve (parameter = chord length, mm), each point's parameter t_i
    (m + 1,) and the largest |C(t_i) − Q_i| (mm); None when no fit within the tolerance
    was found (see the module docstring).
    """
    degree, mult = MODE_SPLINE[mode]
    data = np.empty((2 * len(pts) - 1, 3))  # the points and the middle of each block between them
    data[0::2], data[1::2] = pts, 0.5 * (pts[:-1] + pts[1:])
    t_data = chord_parameters(data)
    t = t_data[0::2]
    inner = ()
    if mode is Compressor.COMPON:
        keep = np.concatenate([[True], np.diff(t) > ZERO_LENGTH_MM])
        inner = tuple(t[keep][COMPON_MAX_BLOCKS : int(keep.sum()) - 1 : COMPON_MAX_BLOCKS])
    fit = fit_points(t_data, data, degree, mult, tol_mm, inner=inner, max_rounds=max_rounds,
                     between=True)
    if fit is None:
        return None
    knots, coef, _ = fit
    dev = float(np.linalg.norm(BSpline(knots, coef, degree)(t) - pts, axis=1).max())
    return PiecewiseCurve.from_bspline(knots, coef, degree), t, dev


def fit_points(t: np.ndarray, pts: np.ndarray, degree: int, mult: int, tol_mm: float,
               tangents: tuple[np.ndarray, np.ndarray] | None = None, inner=(),
               max_rounds: int = 64, between: bool = False) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Knots, control points and largest |C(t_i) − Q_i| of the fit of ``pts`` (m + 1, 3) at
    parameters ``t`` (non-decreasing, mm) within ``tol_mm``, or None (module docstring).

    ``tangents`` (unit start and end directions): the second and the second-last control
    points lie on the lines through the end points along them, at distances ≥ 0 the fit
    chooses, so the curve leaves and arrives along those directions (tangent continuous
    with the neighbouring lines).  ``inner``: initial inner knots.  ``between``: also the
    curve between the points (:data:`BETWEEN_SAMPLES` per interval) must be within
    ``tol_mm`` of the polyline through them (distance to its three nearest segments, an upper
    bound of the exact one); a span where it is not is split like one with a point out.  Each round splits every
    span that has a point out of tolerance (at most ``max_rounds``; a run of m points needs
    about log2(m)).
    """
    length = float(t[-1])
    keep = np.concatenate([[True], np.diff(t) > ZERO_LENGTH_MM])  # zero-length blocks: one point
    tk, qk = t[keep], pts[keep]
    n_fixed = 2 + (2 if tangents is not None else 0)
    if len(tk) < degree + 1 or length <= ZERO_LENGTH_MM or len(tk) < n_fixed:
        return None
    inner = list(inner)
    for _ in range(max_rounds):
        knots = np.concatenate([[0.0] * (degree + 1), np.repeat(inner, mult), [length] * (degree + 1)])
        coef = _lsq_fixed_ends(tk, qk, knots, degree, tangents)
        if coef is None:
            return None
        spl = BSpline(knots, coef, degree)
        err = np.linalg.norm(spl(tk) - qk, axis=1)
        bad = err > tol_mm
        edges = np.concatenate([[0.0], inner, [length]])
        span = np.clip(np.searchsorted(edges, tk, side="right") - 1, 0, len(edges) - 2)
        bad_spans = set(span[bad].tolist())
        if between and not bad_spans:
            u, off = _between_samples(tk)
            far = polyline_distance(spl(u), qk, off) > tol_mm
            bad_spans = set(np.clip(np.searchsorted(edges, u[far], side="right") - 1, 0, len(edges) - 2).tolist())
        if not bad_spans:
            return knots, coef, float(err.max())
        new = []
        for s in sorted(bad_spans):
            inside = tk[(tk > edges[s]) & (tk < edges[s + 1])]
            if len(inside) < 2:
                continue  # cannot split without an empty half
            h = len(inside) // 2
            new.append(0.5 * (inside[h - 1] + inside[h]))
        n_ctrl = len(knots) - degree - 1 + mult * len(new)
        if not new or n_ctrl > len(tk):
            return None
        inner = sorted(inner + new)
    return None


#: Samples of the curve per interval between two data points for ``fit_points(between=True)``.
#: With the points themselves and the block middles as data, 8 samples resolve a cubic's bulge
#: between two data points (at most one inner extremum per coordinate per span piece).
BETWEEN_SAMPLES = 8


def _between_samples(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parameters strictly inside each data interval (BETWEEN_SAMPLES each) and their interval."""
    f = np.arange(1, BETWEEN_SAMPLES) / BETWEEN_SAMPLES
    u = (t[:-1, None] + np.diff(t)[:, None] * f[None, :]).ravel()
    return u, np.repeat(np.arange(len(t) - 1), len(f))


def polyline_distance(q: np.ndarray, vertices: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Distance (N,) of points q (N, 3) to the segments near[i] − 1 … near[i] + 1 of the
    polyline through ``vertices`` (exact per segment; an upper bound of the distance to the
    whole polyline)."""
    a, b = vertices[:-1], vertices[1:]
    out = np.full(len(q), np.inf)
    for k in (-1, 0, 1):
        seg = np.clip(near + k, 0, len(a) - 1)
        ab = b[seg] - a[seg]
        d = q - a[seg]
        t = np.clip(np.einsum("ij,ij->i", d, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
        out = np.minimum(out, np.linalg.norm(d - t[:, None] * ab, axis=1))
    return out


def _lsq_fixed_ends(t: np.ndarray, q: np.ndarray, knots: np.ndarray, degree: int,
                    tangents=None) -> np.ndarray | None:
    """Control points (n, 3) of the least-squares spline with P_0 = q_0, P_n = q_m (P&T eq. 9.63–9.67).

    With ``tangents`` (d0, d1): also P_1 = q_0 + λ0·d0 and P_{n−1} = q_m − λ1·d1, the scalars
    λ0, λ1 ≥ 0 unknowns of the same least-squares problem (coordinates coupled through them).
    None when the normal equations are singular (the knots and parameters break the
    Schoenberg–Whitney condition) or a λ comes out negative (the curve would start backwards).
    """
    a = BSpline.design_matrix(t, knots, degree).tocsc()
    n = a.shape[1]
    if n == 2:
        return None if tangents is not None else np.array([q[0], q[-1]])
    rhs = q - a[:, [0]] @ q[:1] - a[:, [n - 1]] @ q[-1:]
    if tangents is None:
        inner = a[:, 1 : n - 1]
        with warnings.catch_warnings():
            warnings.simplefilter("error", MatrixRankWarning)
            try:
                c = spsolve((inner.T @ inner).tocsc(), inner.T @ rhs)
            except (MatrixRankWarning, RuntimeError):
                return None
        c = np.asarray(c, float).reshape(n - 2, 3)
        if not np.isfinite(c).all():
            return None
        return np.vstack([q[:1], c, q[-1:]])
    if n < 4:
        return None
    d0, d1 = (np.asarray(d, float) for d in tangents)
    rhs = rhs - a[:, [1]] @ q[:1] - a[:, [n - 2]] @ q[-1:]
    # unknowns: λ0, λ1, then P_2 … P_{n−3} coordinate by coordinate; rows: 3 per point
    free = a[:, 2 : n - 2]
    blocks = [sparse.hstack([a[:, [1]] * d0[c], a[:, [n - 2]] * -d1[c]]
                            + [free if k == c else sparse.csc_matrix(free.shape) for k in range(3)])
              for c in range(3)]
    big = sparse.vstack(blocks).tocsc()
    b = np.concatenate([rhs[:, c] for c in range(3)])
    with warnings.catch_warnings():
        warnings.simplefilter("error", MatrixRankWarning)
        try:
            x = spsolve((big.T @ big).tocsc(), big.T @ b)
        except (MatrixRankWarning, RuntimeError):
            return None
    x = np.atleast_1d(np.asarray(x, float))
    if not np.isfinite(x).all() or x[0] < 0 or x[1] < 0:
        return None
    m = free.shape[1]
    mid = x[2:].reshape(3, m).T
    return np.vstack([q[:1], q[:1] + x[0] * d0, mid, q[-1:] - x[1] * d1, q[-1:]])
