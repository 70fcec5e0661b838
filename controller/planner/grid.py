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
