"""Planner stage: Path + machine -> PathSamples -> FeedPlan (s(t), v(t), a(t) along the path).

Input: the path stage's :class:`~controller.path.Path` and the machine model, read once by
``samples.path_samples`` into :class:`PathSamples` (the planner grid) and
:class:`PlannerLimits`.  Output: :class:`FeedPlan` (constant-jerk pieces) with its
:class:`VelocityLimit` (v_lim(s) and why it binds).

How a feed is planned, once, from the grid to the pieces (each step's module says the details)::

    Path r(s), T, K, Q
      │  samples.py / grid.py   the grid: every 0.25 mm on curves (finer where K, Q change or T
      │                         turns), on straight blocks only near the ends (stopping distance);
      ▼                         per sample r, T, K, Q, F, line, arc id, knees, curvature jumps
    PathSamples
      │  velocity_limit.py      caps at which a constant speed is possible, the lowest wins and is
      │                         remembered (LimitReason): F × override, axis velocity v·|T_i|,
      │                         centripetal accel v²·|K_i| and jerk v³·|Q_i| (exact per axis),
      │                         one speed per arc, knees (MD32310; SOFT: knee jerk, MD32432),
      │                         curvature jumps (MD32432), chord error, stops; then the
      │                         look-ahead: stop within the next N blocks (lookahead.py);
      ▼                         path budgets A(s), J(s) along T (budget.py)
    VelocityLimit ──────────────────────────────────────────────┐
      │  soft.py (SOFT) / brisk.py (BRISK)                       │ axis_check.py (exact mode):
      │    critical points at the minima of v_lim, backward and  │ evaluate the plan at the curved
      │    forward passes (grbl's planner in S-curve form), one  │ samples against the exact sums
      │    closed-form profile per piece (pieces.py, scurve.py;  │ |s̈·T_i + v²·K_i| ≤ a_i,
      │    ruckig as safety net), refined where a piece crosses  │ |s⃛·T_i + 3vs̈K_i + v³Q_i| ≤ j_i;
      │    v_lim ◀───────────────────────────────────────────────┘ where one exceeds by r, lower
      ▼                                                              v_lim and A, J there by 1/r
    FeedPlan (t0, s0, v0, a0, j per piece)                           and re-plan: a fixed point,
                                                                     caps only go down

No share of an axis limit is fixed in advance (``accel_split = "exact"``): where speed and path
acceleration trade against each other, the loop on the right finds the trade; ``"md20602"``
reserves the Sinumerik shares on curved elements instead.  ``reference.reference_time`` gives
the toppra lower bound of the cycle time (acceleration only; imported on its own: toppra is slow
to import).

Only ``samples`` reads the stages before it (controller.path, controller.nc); the planner must
not import ipo, drives, analysis, cli or study.
"""

from controller.planner.plan import plan_feed
from controller.planner.samples import DEFAULT_STEP_MM, path_samples, profile_for
from controller.planner.types import (
    FeedPlan,
    LimitReason,
    PathSamples,
    PlannerLimits,
    Profile,
    VelocityLimit,
)
from controller.planner.velocity_limit import velocity_limit

__all__ = [
    "DEFAULT_STEP_MM",
    "FeedPlan",
    "LimitReason",
    "PathSamples",
    "PlannerLimits",
    "Profile",
    "VelocityLimit",
    "path_samples",
    "plan_feed",
    "profile_for",
    "velocity_limit",
]
