"""Planner grid: where the samples must be denser than the nominal step for v_lim to hold.

The planner sees the path only at its samples and erodes the smooth caps by one sample
(``velocity_limit.py``), so a cap is enforced between two samples as long as it does not dip
below the lower of the two between them.  That holds where T, K, Q vary slowly over a step.  It
fails where the curvature changes on a scale shorter than the step: a B-spline whose control
legs change length abruptly (compensation inserts control points 0.2 mm apart after 1 mm legs,
at uniform parameter intervals PL=1) concentrates its curvature change in a few hundredths of
a millimetre, and |Q| = dK/ds there is 10× what the samples around it show; the axis jerk
v³·Q_i of the set-points then exceeds the limit although v_lim holds at every sample.

``refine_grid`` bisects every interval (1) whose midpoint has a lower smooth cap (the lower
envelope of the axis velocity, centripetal acceleration and jerk, and chord-error caps,
clipped at the feed) than (1 - rel_tol) × the lower of its two ends, (2) whose midpoint K or
Q is not what the ends predict (a curvature feature between the samples: the axis check,
which takes the geometry linear between samples, would not see it), or (3) over which the
tangent turns by more than ``MAX_TURN_RAD``, and repeats on the new halves until none holds,
the interval reaches ``min_step_mm`` or after ``max_rounds``.  The
caps are the planner's own (``velocity_limit.smooth_cap``), so the grid is as fine as the
planner needs and no finer: straight lines (K = Q = 0 at both ends) are never evaluated, a
smooth curve is refined around cap minima and curvature features between samples and where it turns fast.

Straight owners (:func:`nominal_grid`): the nominal grid is every ``step_mm`` on every block, but
on a block that is all straight line nothing the planner reads depends on s away from its two
ends: T is constant and K = Q = 0, so the feed, the axis velocity and rapid caps, the budgets A
and J and every smooth cap are constant; the look-ahead cap binds only within a stopping
distance of the block's end (its horizon ends at or after it), the transition caps act at the
joints, and the planner's critical points are v_lim's minima, which on a constant stretch are
its ends.  So a line keeps the nominal samples within ``zone_mm`` of each end (the samples of
today's uniform grid there, so the plan near the joints is the very same) and, towards its
middle, every other sample of that uniform grid with gaps 2, 4, 8, ... nominal steps up to
``max_step_mm``: a 1 km line costs O(zone/step + log(L/step) + L/max_step) samples, not L/step.

Cost: one path evaluation per tested midpoint: every interval of a curve once, then only the
halves of refined intervals (O(N + refined·rounds)).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from controller.planner.axis_check import REL_TOL as AXIS_CHECK_REL_TOL
from controller.planner.budget import AxisGeometry
from controller.planner.types import PlannerLimits
from controller.planner.velocity_limit import smooth_cap

#: A midpoint cap below (1 - REL_TOL) x the lower end cap is a dip the samples miss.  The
#: jerk caps go with v³, so a dip δ in speed is 3·δ of axis jerk: δ = 0.1 % keeps it within
#: the 0.5 % of the set-point limit checks (``controller.ipo.limits``); 1 % let arcs of
#: R = 0.13 mm run 0.5 % above their centripetal jerk cap.
REL_TOL = 1e-3
#: K and Q at the midpoint must match what the ends predict (cubic Hermite of K from K, Q at
#: both ends; Q linear) within this share of their size (estimate: 0.2 missed the B-spline
#: and blend knots whose v³·Q_i broke the axis jerk by 2–14 %; 0.05 resolves every corpus
#: program, 0.005 moves the test piece's time by 0.3 % more at 1.4× the samples).
MODEL_TOL = 0.05
#: The tangent may turn at most this much between two samples: the axis check
#: (``axis_check.py``) takes T, K, Q linear between samples, whose error over a turn θ is
#: 1 − cos(θ/2) ≈ θ²/8 of their size; θ²/8 = axis_check.REL_TOL gives θ = √(8·REL_TOL).
MAX_TURN_RAD = math.sqrt(8.0 * AXIS_CHECK_REL_TOL)
#: Intervals are not split below this length, mm.
MIN_STEP_MM = 0.001
#: Bisection rounds at most (0.25 mm / 2^8 ~ 1 µm).
MAX_ROUNDS = 8

#: s (M,) -> (T, K, Q), each (M, 3): the path's first three derivatives by arc length.
Derivatives = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _caps(t, k, q, limits: PlannerLimits, with_jerk: bool) -> np.ndarray:
    return smooth_cap(AxisGeometry(t, k, q, limits), limits, with_jerk)


def _norm(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ij,ij->i", x, x))


def _unresolved(h, k_lo, q_lo, k_hi, q_hi, k_mid, q_mid, tol: float) -> np.ndarray:
    """True where the midpoint's K or Q is not what the ends predict (a feature between samples)."""
    k_pred = 0.5 * (k_lo + k_hi) + (0.125 * h)[:, None] * (q_lo - q_hi)  # cubic Hermite at the middle
    q_pred = 0.5 * (q_lo + q_hi)
    k_size = np.maximum(np.maximum(_norm(k_lo), _norm(k_hi)), _norm(k_mid))
    q_size = np.maximum(np.maximum(_norm(q_lo), _norm(q_hi)), _norm(q_mid))
    return (_norm(k_mid - k_pred) > tol * k_size) | (_norm(q_mid - q_pred) > tol * q_size)


def refine_grid(s_mm: np.ndarray, derivatives: Derivatives, limits: PlannerLimits, v_cap_mm_s,
                *, with_jerk: bool = True, rel_tol: float = REL_TOL, model_tol: float = MODEL_TOL,
                min_step_mm: float = MIN_STEP_MM, max_rounds: int = MAX_ROUNDS) -> np.ndarray:
    """Add samples where a smooth cap of the planner dips, or the curvature is not resolved,
    between two samples.

    Parameters
    ----------
    s_mm : ndarray, shape (N,)
        The nominal grid (strictly increasing; every sample is kept).
    derivatives : callable
        s (M,) -> (T, K, Q), each (M, 3), e.g. ``lambda s: path.evaluate(s, 3)[1:]``.
    limits : PlannerLimits
        Machine limits (the caps depend on them).
    v_cap_mm_s : float or ndarray, shape (N,)
        Highest speed the plan may have at each sample (the programmed feed): caps above it
        need no resolution.  An interval uses the higher of its two ends.
    with_jerk : bool
        Include the centripetal jerk cap (SOFT).

    Returns
    -------
    ndarray, shape (M,) >= (N,)
        The refined grid, sorted, containing ``s_mm``.
    """
    s = np.asarray(s_mm, dtype=float)
    if s.size < 2:
        return s.copy()
    t, k, q = (np.asarray(x, dtype=float) for x in derivatives(s))
    feed = np.broadcast_to(np.asarray(v_cap_mm_s, dtype=float), s.shape)
    cap = np.minimum(_caps(t, k, q, limits, with_jerk), feed)
    flat = ~np.any(k != 0.0, axis=1) & ~np.any(q != 0.0, axis=1)
    lo = np.flatnonzero(~(flat[:-1] & flat[1:]))  # intervals to test: [s[lo], s[lo + 1]]
    hi = lo + 1
    # per interval: ends (s, cap, K, Q) and the feed
    iv = [s[lo], s[hi], cap[lo], cap[hi], k[lo], k[hi], q[lo], q[hi], np.maximum(feed[lo], feed[hi])]
    added: list[np.ndarray] = []
    for _ in range(max_rounds):
        keep = (iv[1] - iv[0]) > 2.0 * min_step_mm
        iv = [x[keep] for x in iv]
        s_lo, s_hi, c_lo, c_hi, k_lo, k_hi, q_lo, q_hi, f_iv = iv
        if s_lo.size == 0:
            break
        mid = 0.5 * (s_lo + s_hi)
        t_m, k_m, q_m = (np.asarray(x, dtype=float) for x in derivatives(mid))
        c_m = np.minimum(_caps(t_m, k_m, q_m, limits, with_jerk), f_iv)
        c_end = np.minimum(c_lo, c_hi)
        dip = c_m < (1.0 - rel_tol) * c_end
        turn = (s_hi - s_lo) * np.maximum(np.maximum(_norm(k_lo), _norm(k_hi)), _norm(k_m)) > MAX_TURN_RAD
        split = dip | turn | _unresolved(s_hi - s_lo, k_lo, q_lo, k_hi, q_hi, k_m, q_m, model_tol)
        if not np.any(split):
            break
        added.append(mid[split])
        m, cm, km, qm = mid[split], c_m[split], k_m[split], q_m[split]
        iv = [np.concatenate(pair) for pair in (
            (s_lo[split], m), (m, s_hi[split]), (c_lo[split], cm), (cm, c_hi[split]),
            (k_lo[split], km), (km, k_hi[split]), (q_lo[split], qm), (qm, q_hi[split]),
            (f_iv[split], f_iv[split]))]
    if not added:
        return s.copy()
    return np.unique(np.concatenate([s, *added]))


#: Largest planner step on a straight block, mm (estimate: the planner needs no sample in a
#: line's middle, so this only keeps the per-sample outputs that are read off the grid, the
#: feed figure, the slowest zones and the per-line feed minima, at one sample per metre on a
#: long line; ``test_line_grid_does_not_decide_the_plan`` shows the plan does not depend on it).
MAX_STEP_MM = 1000.0


def _sparse_indices(n: int, zone: int, cap: int) -> np.ndarray:
    """Indices into the uniform grid 0..n of one straight block that the planner keeps: 0..zone
    and n-zone..n, and from there towards the middle gaps of 2, 4, 8, ... steps up to ``cap``
    steps, then ``cap`` steps; the span left in the middle is split evenly so that no gap is
    above the one before it nor below half of it (each gap within 2x of its neighbours)."""
    if cap < 2:
        return np.arange(n + 1)
    left = list(range(zone + 1))
    gap = 2
    while gap < cap and 2 * (left[-1] + gap) <= n:  # the doubling gaps: O(log cap)
        left.append(left[-1] + gap)
        gap *= 2
    gap = min(gap, cap)
    count = max(0, (n // 2 - left[-1]) // gap)  # then steps of cap (O(L / max_step))
    cruise = left[-1] + gap * np.arange(1, count + 1, dtype=np.int64)
    side = np.concatenate([np.asarray(left, dtype=np.int64), cruise])
    last_gap = int(side[-1] - side[-2]) if side.size > 1 else 1
    span = n - 2 * int(side[-1])
    if 0 < 2 * span < last_gap:  # a middle gap under half its neighbours: merge it with them
        side = side[:-1]
        span += 2 * last_gap
    parts = max(1, -(-span // last_gap))  # ceil: each part <= last_gap, and >= last_gap / 2
    middle = side[-1] + (np.arange(1, parts) * span) // parts
    return np.unique(np.concatenate([side, middle, n - side]))


def nominal_grid(begin_mm: np.ndarray, end_mm: np.ndarray, step_mm: float, straight: np.ndarray,
                 zone_mm: np.ndarray, max_step_mm: float = MAX_STEP_MM) -> np.ndarray:
    """The nominal planner grid (M,), mm, sorted: each block [begin_k, end_k] (K,) in equal steps
    of at most ``step_mm`` (its begin is a sample, the last end too), except the ``straight``
    blocks (K,) bool, whose samples are the uniform ones within ``zone_mm`` (K,) of each end and
    a geometrically sparser subset of them towards the middle, no gap above ``max_step_mm``
    (module docstring).  A straight block too short to save samples keeps the uniform grid."""
    begin = np.asarray(begin_mm, dtype=float)
    end = np.asarray(end_mm, dtype=float)
    if begin.size == 0:
        return np.zeros(1)
    counts = np.maximum(1, np.ceil((end - begin) / step_mm - 1e-9)).astype(np.intp)
    h = (end - begin) / counts
    with np.errstate(divide="ignore", invalid="ignore"):
        zone = np.where(h > 0, np.ceil(np.asarray(zone_mm, dtype=float) / np.where(h > 0, h, 1.0)), 0.0)
        cap = np.where(h > 0, np.floor(max_step_mm / np.where(h > 0, h, 1.0)), 1.0)
    zone = np.minimum(zone, counts).astype(np.intp)  # (an infinite zone keeps every sample)
    # sparse only where it saves: the kept zones and a first doubling gap leave room
    sparse = np.asarray(straight, dtype=bool) & (counts > 2 * zone + 8) & (cap >= 2)
    dense_counts = np.where(sparse, 0, counts)
    first = np.repeat(np.cumsum(dense_counts) - dense_counts, dense_counts)
    local = np.arange(dense_counts.sum()) - first
    parts = [np.repeat(begin, dense_counts) + local * np.repeat(h, dense_counts)]
    for k in np.flatnonzero(sparse):
        idx = _sparse_indices(int(counts[k]), int(zone[k]), int(min(cap[k], counts[k])))
        parts.append(begin[k] + idx[:-1] * h[k])  # the end is the next block's begin
    parts.append(np.array([end[-1]]))
    return np.unique(np.concatenate(parts))
