"""Feed planning stage: PathSamples + PlannerLimits -> FeedPlan.

``velocity_limit`` (caps and why they bind) -> ``plan_soft`` (ruckig, jerk-limited) or
``plan_brisk`` (trapezoid) -> ``FeedPlan``.  Both strategies respect the same v_lim(s) and the
look-ahead cap; they differ only in how the path acceleration may change.

Errors: what the user can fix (a programmed feed that is not positive) is a ``PlanningError``
naming the NC line.  Anything else is a bug of vcnc and propagates as it is; a failed internal
consistency check (``PlannerInternalError``) gets a note naming the NC line where it failed,
for the bug report.
"""

from __future__ import annotations

import numpy as np

from controller.planner.brisk import plan_brisk
from controller.planner.axis_check import AxisCheck
from controller.planner.budget import AxisGeometry, PathBudget
from controller.planner.soft import plan_soft
from controller.planner.types import FeedPlan, PathSamples, PlannerInternalError, PlannerLimits, Profile
from controller.planner.velocity_limit import velocity_limit


def _line_table(samples: PathSamples) -> tuple[np.ndarray, np.ndarray]:
    """(s where a line starts, line number): a boundary sample already counts for the new line."""
    change = np.flatnonzero(np.diff(samples.line) != 0)
    starts = np.concatenate([[0.0], samples.s_mm[change]])
    lines = np.concatenate([samples.line[:1], samples.line[change + 1]])
    return starts, lines


def plan_feed(
    samples: PathSamples,
    limits: PlannerLimits,
    profile: Profile = Profile.SOFT,
    *,
    lookahead: bool = True,
) -> FeedPlan:
    """Plan the motion along the path: s(t), v(t), a(t), j(t) as constant-jerk pieces.

    Parameters
    ----------
    samples : PathSamples
        The path on its arc-length grid.
    limits : PlannerLimits
        Machine limits.
    profile : Profile
        SOFT (jerk-limited, ruckig) or BRISK (acceleration-limited trapezoid).
    lookahead : bool
        Apply the look-ahead buffer cap (``limits.lookahead_blocks``).

    Returns
    -------
    FeedPlan
        Starts and ends at rest; v(s) <= v_lim(s) at every sample; |s̈| <= a_path, and for
        SOFT |s⃛| <= j_path.

    Raises
    ------
    PlanningError
        A programmed feed that is not positive and finite (the message names the NC line).
    PlannerInternalError
        An internal consistency check failed (a bug; a note names the NC line).
    """
    try:
        return _plan_feed(samples, limits, profile, lookahead)
    except PlannerInternalError as exc:
        exc.add_note(f"at {_where(samples, exc.s_mm)}: the feed planner failed, this is a vcnc bug "
                     "(please report it with the program)")
        raise


def _where(samples: PathSamples, s_mm: float | None) -> str:
    """The NC line at s (or the program's line range when s is not known)."""
    if s_mm is None or not np.isfinite(s_mm):
        return f"NC lines {samples.line[0]}-{samples.line[-1]}"
    k = int(np.clip(np.searchsorted(samples.s_mm, s_mm, side="right") - 1, 0, samples.s_mm.size - 1))
    return f"NC line {samples.line[k]} (s = {s_mm:.3f} mm)"


def _plan_feed(samples: PathSamples, limits: PlannerLimits, profile: Profile, lookahead: bool) -> FeedPlan:
    geo = AxisGeometry.from_samples(samples, limits)
    vl = velocity_limit(samples, limits, profile, lookahead=lookahead, geometry=geo)
    budget = PathBudget(vl.a_path_mm_s2, vl.j_path_mm_s3)
    soft = profile is Profile.SOFT
    check = None
    if limits.exact:  # the axis check on the planner's own arrays (see axis_check.py)
        def check(v_lim, reason, axis):
            out = AxisCheck(geo, budget, v_lim, reason, axis, jerk=soft)
            out.hold_speed = samples.arc_id >= 0
            return out
    if soft:
        t0, s0, v0, a0, j, dur, vl = plan_soft(vl, budget, check)
    else:
        t0, s0, v0, a0, j, dur, vl = plan_brisk(vl, budget, check)
    starts, lines = _line_table(samples)
    return FeedPlan(
        t0_s=t0, s0_mm=s0, v0_mm_s=v0, a0_mm_s2=a0, j_mm_s3=j, piece_duration_s=dur,
        duration_s=float(t0[-1] + dur[-1]), length_mm=samples.length_mm, profile=profile,
        limit=vl, line_start_s_mm=starts, line_no=lines,
    )
