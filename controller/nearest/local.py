"""Local nearest points: the nearest point of a reference near each query point's own place on it.

A query point p often has a *home* on the reference, a parameter s_h where it belongs: the
actual position of an IPO cycle belongs to the commanded s of that cycle, a CAM point to the
end of its own block on the controller path.  The **local nearest point** of p is its nearest
point among the segments of the reference whose parameter range meets [s_h − W, s_h + W], with
a half-width derived per point from its own distance to its home:

    W = max(LOCAL_REACH · R, s_h − s_k, s_{k+1} − s_h),    R = |p − c(s_h)|

(c: the reference polyline, LOCAL_REACH = 3, [s_k, s_{k+1}] the segment holding s_h), so the
window holds at least that segment and the segments before and after it: a corner of the
reference at either end of the home segment is judged with both its legs whatever its angle, and
on a dense sample of an exact curve a feature shorter than a sample (a micron-sized hairpin of
the CAM data) is never cut by the window's end (the Newton refinement starts from the segment
the global search would start from).

R is an upper bound of the distance of p to the reference (c(s_h) is one of its points), so the
nearest point lies in the ball of radius R around p.  The window provably holds the global
nearest point on every reference that does not come back near p by another pass: on a straight
reference the foot is within R (in arc length) of the home, on an arc of radius >= 2R within
2R, and at a corner that turns by up to 90° within 3R (home at distance a from the corner on the
first leg, foot at y on the second: a <= x + R and x <= y <= R, so a + y <= 3R).  A pass that
comes back later (a retraced line, the next turn of a repeated circle or a multi-turn arc, a
hairpin) is outside the window and is not an answer: the local nearest point is "the same place
on the path", which a global search cannot tell from another pass lying on top of it (only the
segments next to the home segment remain candidates).

The cost per point is that of the window's segments near p (a branch and bound on runs of
segments, :func:`~controller.nearest.window.window_search`), so it does not grow with the number
of passes: retraced paths cost per point what any other path does.
"""

from __future__ import annotations

from bisect import bisect_right

import numpy as np

from controller.nearest.curve import Curve, Projection, as_points
from controller.nearest.exact import project
from controller.nearest.index import PolylineIndex
from controller.nearest.segments import DEFAULT_BUDGET_PAIRS, norm2

#: W / R, derived (module docstring): the window that holds the foot on a straight reference,
#: an arc of radius >= 2R and a corner turning by up to 90°.
LOCAL_REACH = 3.0


def home_points(curve: Curve, s_home_mm: np.ndarray) -> np.ndarray:
    """The points (N, 3) mm of the polyline ``curve`` at parameters ``s_home_mm`` (N,), clamped to
    [s_0, s_end] (linear between vertices; at a repeated s, one of its vertices)."""
    s = np.clip(np.asarray(s_home_mm, dtype=float).reshape(-1), curve.s_mm[0], curve.s_mm[-1])
    out = np.empty((s.size, 3))
    for c in range(3):
        out[:, c] = np.interp(s, curve.s_mm, curve.pos_mm[:, c])
    return out


def local_window_mm(points_mm: np.ndarray, curve: Curve, s_home_mm: np.ndarray) -> np.ndarray:
    """Half-width W = max(LOCAL_REACH · |p − c(s_h)|, s_h − s_k, s_{k+1} − s_h) (N,) mm of the local
    search of each point (module docstring; [s_k, s_{k+1}] the segment holding s_h); points
    (N, 3) mm, homes (N,) mm on ``curve``."""
    p = as_points(points_mm)
    s = curve.s_mm
    s_home = np.clip(np.asarray(s_home_mm, dtype=float).reshape(-1), s[0], s[-1])
    k = np.clip(np.searchsorted(s, s_home, side="right") - 1, 0, max(s.size - 2, 0))
    # a few ulps past the home segment's ends, so that rounding of s_h ± W never drops a neighbour
    ulps = 4.0 * np.spacing(max(abs(float(s[-1])), abs(float(s[0])), 1.0))
    neighbours = np.maximum(s_home - s[k], s[np.minimum(k + 1, s.size - 1)] - s_home) + ulps
    return np.maximum(LOCAL_REACH * np.sqrt(norm2(p - home_points(curve, s_home))), neighbours)


def project_local(points_mm: np.ndarray, reference: Curve | PolylineIndex, s_home_mm: np.ndarray, *,
                  budget_pairs: int = DEFAULT_BUDGET_PAIRS) -> Projection:
    """Local nearest points (module docstring) of points (N, 3) mm on ``reference`` around their
    homes ``s_home_mm`` (N,) mm (on the reference's parameter).

    Segment-exact among the window's segments on a polyline; on a reference with ``evaluate``
    the window's nearest segment is refined by Newton steps on the exact curve
    (:func:`~controller.nearest.exact.project_to_curve`, within ±1 sample of that segment).
    Ties go to the lowest segment index.

    Returns
    -------
    Projection
    """
    curve = reference.curve if isinstance(reference, PolylineIndex) else reference
    p = as_points(points_mm)
    s_home = np.asarray(s_home_mm, dtype=float).reshape(-1)
    if s_home.size != len(p):
        raise ValueError(f"project_local: s_home_mm must have N = {len(p)} entries, got {s_home.size}")
    if curve.n_segments == 0:
        raise ValueError("project_local: the reference needs at least 2 vertices")
    return project(p, curve, s_hint_mm=s_home, window_mm=local_window_mm(p, curve, s_home),
                   budget_pairs=budget_pairs)


def ordered_homes(points_mm: np.ndarray, reference: Curve | PolylineIndex) -> np.ndarray:
    """Homes (K,) mm on ``reference`` for points (K, 3) mm given in path order, when nobody says
    where the reference passes them (e.g. a CAM polyline read from a file).

    Each point's global nearest point gives its parameter s_k; the longest non-decreasing
    subsequence of the s_k is kept (points on the order of the path), and every other point (one
    nearer to another pass than to its own) gets its home by linear interpolation, in point
    index, between the kept points before and after it (the first kept point's s before the
    first, the last one's after the last).  The result is non-decreasing.
    """
    s = project(points_mm, reference).s_mm
    keep = _longest_non_decreasing(s)
    return np.interp(np.arange(s.size, dtype=float), keep.astype(float), s[keep])


def _longest_non_decreasing(x: np.ndarray) -> np.ndarray:
    """Indices (ascending) of a longest non-decreasing subsequence of x (K,) (patience sorting,
    O(K log K); among equally long ones, the one ending on the smallest values)."""
    tails: list[float] = []  # smallest tail value of a subsequence of each length
    tail_index: list[int] = []
    before = np.empty(x.size, np.int64)
    for i, v in enumerate(x.tolist()):
        k = bisect_right(tails, v)
        before[i] = tail_index[k - 1] if k else -1
        if k == len(tails):
            tails.append(v)
            tail_index.append(i)
        else:
            tails[k], tail_index[k] = v, i
    out = []
    i = tail_index[-1] if tail_index else -1
    while i >= 0:
        out.append(i)
        i = int(before[i])
    return np.asarray(out[::-1], dtype=np.int64)
