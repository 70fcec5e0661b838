"""BRISK feed planner: VelocityLimit -> FeedPlan pieces (acceleration-limited, trapezoidal speed).

grbl's reverse and forward passes, done exactly and vectorised on the sample grid.  With the
path acceleration a_k constant on interval k (the lower a_path of its two samples), braking
and accelerating are linear in v²:

    backward:  v_k² <= v_k+1² + 2·a_k·Δs_k      forward:  v_k+1² <= v_k² + 2·a_k·Δs_k

With W_k = Σ_{i<k} a_i·Δs_i both recurrences become running minima, so each pass is one
``np.minimum.accumulate``:

    v_k² + 2·W_k = min(v_lim,k² + 2·W_k, v_k+1² + 2·W_k+1)    (reverse running minimum)
    v_k² - 2·W_k = min(v_lim,k² - 2·W_k, v_k-1² - 2·W_k-1)    (running minimum)

The plan is the lower of the two envelopes.  On each interval v² is linear in s, i.e. the
acceleration is constant: a piece with a = (v_k+1² - v_k²)/(2·Δs) lasting 2·Δs/(v_k + v_k+1)
(an interval between two stops becomes a triangle).  Jerk is zero inside the pieces and
unbounded at their joints: that is BRISK.
"""

from __future__ import annotations

import numpy as np

from controller.planner.axis_check import WorkingLimit
from controller.planner.budget import PathBudget
from controller.planner.types import PlannerInternalError, VelocityLimit


def brisk_speeds(vl: VelocityLimit) -> tuple[np.ndarray, np.ndarray]:
    """Planned speed at every sample (N,) in mm/s and the interval accelerations (N-1,)."""
    ds = np.diff(vl.s_mm)
    a_int = np.minimum(vl.a_path_mm_s2[:-1], vl.a_path_mm_s2[1:])
    w = np.concatenate([[0.0], np.cumsum(a_int * ds)])
    v2_lim = vl.v_mm_s**2
    back = np.minimum.accumulate((v2_lim + 2.0 * w)[::-1])[::-1] - 2.0 * w
    fwd = np.minimum.accumulate(v2_lim - 2.0 * w) + 2.0 * w
    v = np.sqrt(np.clip(np.minimum(back, fwd), 0.0, v2_lim))
    return v, a_int


#: Passes of the exact mode's axis check at most (each pass is O(N); caps only go down).
MAX_PASSES = 500


def _checked_speeds(work: WorkingLimit, check) -> tuple[np.ndarray, np.ndarray]:
    """``brisk_speeds`` under the exact axis check: plan, judge every curved sample with the
    acceleration of both intervals next to it, lower the caps where an axis is above its
    limit (``axis_check.py``), plan again, until no sample is."""
    ds = np.diff(work.s_mm)
    for _ in range(MAX_PASSES):
        v, a_int = brisk_speeds(work)
        if check is None:
            return v, a_int
        acc = (v[1:] ** 2 - v[:-1] ** 2) / (2.0 * ds)
        n = v.size
        idx = np.concatenate([np.arange(1, n), np.arange(n - 1)])  # after interval k-1, before interval k
        a = np.concatenate([acc, acc])
        on = np.flatnonzero(check.curved[idx])
        if check.tighten(idx[on], v[idx[on]], a[on], np.zeros(on.size)).size == 0:
            return v, a_int
    raise PlannerInternalError(f"BRISK planner: the axis check did not converge in {MAX_PASSES} passes")


def plan_brisk(vl: VelocityLimit, budget: PathBudget | None = None, check_axes=None) -> tuple:
    """Plan acceleration-limited motion under v_lim.

    Parameters
    ----------
    vl : VelocityLimit
        The velocity-limit curve with the path acceleration limit.
    budget : PathBudget, optional
        The path limits (default: the VelocityLimit's); the exact mode lowers them.
    check_axes : callable, optional
        The exact mode: ``check_axes(v_lim, reason, axis)`` -> an ``AxisCheck`` on these
        writable arrays.

    Returns
    -------
    t0_s, s0_mm, v0_mm_s, a0_mm_s2, j_mm_s3, duration_s : ndarray, shape (P,)
        Constant-acceleration pieces (j = 0) in time order.
    limit : VelocityLimit
        The velocity limit the plan keeps (``vl``, lowered by the axis check where it acted).
    """
    budget = PathBudget(vl.a_path_mm_s2, vl.j_path_mm_s3) if budget is None else budget
    work = WorkingLimit(vl, budget)
    check = None if check_axes is None else check_axes(work.v_mm_s, work.reason, work.axis)
    if check is not None and not check.any_curved():
        check = None
    v, a_int = _checked_speeds(work, check)
    ds = np.diff(work.s_mm)
    v0, v1 = v[:-1], v[1:]
    rest = (v0 + v1) <= 0.0  # between two stops: accelerate half way, brake the other half
    with np.errstate(divide="ignore", invalid="ignore"):
        dur = np.where(rest, 0.0, 2.0 * ds / (v0 + v1))
        acc = np.where(rest, 0.0, (v1 * v1 - v0 * v0) / (2.0 * ds))
    reps = np.where(rest, 2, 1)
    interval = np.repeat(np.arange(ds.size), reps)
    second = np.arange(interval.size) - np.repeat(np.cumsum(reps) - reps, reps) == 1
    s0, vv, aa, dd = work.s_mm[interval], v0[interval], acc[interval], dur[interval]
    if np.any(rest):
        k = interval[second]
        half = np.sqrt(ds[k] / a_int[k])
        first = np.flatnonzero(second) - 1
        s0[second] = work.s_mm[k] + 0.5 * ds[k]
        vv[second] = a_int[k] * half
        aa[first], aa[second] = a_int[k], -a_int[k]
        dd[first], dd[second] = half, half
    t0 = np.concatenate([[0.0], np.cumsum(dd)[:-1]])
    return t0, s0, vv, aa, np.zeros_like(aa), dd, work.limit()
