"""The exact mode's axis check: a plan's own (v, s̈, s⃛) against every axis limit, and the
per-sample tightening that makes the next plan fit.

In the exact mode (``accel_split = "exact"``) the velocity limit holds only the caps at which a
constant speed is possible, and the path limits A(s), J(s) are the whole axis limits along the
tangent.  Where speed and path acceleration trade against each other, the planner does not
guess a share: it plans, evaluates its plan at the curved samples and, at each sample where an
axis exceeds its limit by the ratio r > 1,

    accel   |s̈·T_i + v²·K_i| = r·a_i:                  v_lim <= v/√r,      A <= A/r
    jerk    |s⃛·T_i + 3·v·s̈·K_i + v³·Q_i| = r·j_i:      v_lim <= v/r^(1/3), A <= A/r^(2/3), J <= J/r

i.e. every term of the violated sum is scaled by 1/r (the speed terms through the plan's own
speed v there, the path terms through the sample's budgets), so the sum fits if the next plan
uses its budgets in the same way.  On an arc, which runs at one speed, v_lim is kept and A, J
alone are lowered (by 1/r).  The planner then re-plans the pieces over those samples
(``soft.py`` in its refinement rounds, ``brisk.py`` by passes) until no curved sample exceeds
its limits by more than ``REL_TOL``.  Caps only go down, so the plan's speed at every sample
only goes down and the iteration ends; the budgets are lowered only where a plan broke a
limit, so every other sample keeps the whole axis limits.
"""

from __future__ import annotations

import numpy as np

from controller.planner.budget import AxisGeometry, PathBudget
from controller.planner.types import LimitReason, VelocityLimit

#: A curved sample passes when every axis is within this share above its limit: a fifth of the
#: 0.5 % tolerance of the set-point limit checks (``controller.ipo.limits``), which also see the
#: path between samples.
REL_TOL = 1e-3


class AxisCheck:
    """Checks plans against the exact axis sums at the curved samples and lowers the caps.

    ``v_lim``, ``reason``, ``axis`` (N,) are the planner's own writable arrays (the velocity
    limit and why it binds); ``budget`` holds A, J.  ``jerk``: judge the jerk sums (SOFT).
    """

    def __init__(self, geo: AxisGeometry, budget: PathBudget, v_lim: np.ndarray, reason: np.ndarray,
                 axis: np.ndarray, jerk: bool = True):
        self.geo, self.budget, self.jerk = geo, budget, jerk
        self.v_lim, self.reason, self.axis = v_lim, reason, axis
        self.curved = geo.curved
        self.hold_speed = np.zeros(self.curved.size, dtype=bool)  # arcs: one speed, lower A and J only
        self.rounds = 0  # rounds that lowered something

    def any_curved(self) -> bool:
        return bool(self.curved.any())

    def tighten(self, idx: np.ndarray, v: np.ndarray, a: np.ndarray, j: np.ndarray, tkq=None) -> np.ndarray:
        """Judge the plan's (v, s̈, s⃛) (M,) at samples ``idx`` (M,) and lower v_lim, A and J
        there where an axis is above its limit (module docstring).  ``tkq``: the geometry
        (T, K, Q, each (3, M)) of points between samples, judged for the sample ``idx``
        next to each.  Returns the samples lowered."""
        r_a, ax_a, r_j, ax_j = self.geo.use(idx, v, a, j if self.jerk else np.zeros_like(j), tkq)
        if not self.jerk:
            r_j = np.zeros_like(r_j)
        bad = (r_a > 1.0 + REL_TOL) | (r_j > 1.0 + REL_TOL)
        if not bad.any():
            return idx[:0]
        j = np.asarray(j, dtype=float)
        idx, v, r_a, ax_a, r_j, ax_j = (x[bad] for x in (idx, v, r_a, ax_a, r_j, ax_j))
        r_a, r_j = np.maximum(r_a, 1.0), np.maximum(r_j, 1.0)
        f_va, f_vj = 1.0 / np.sqrt(r_a), r_j ** (-1.0 / 3.0)
        hold = self.hold_speed[idx]  # the path terms alone take the whole reduction there
        f_a = np.where(hold, np.minimum(1.0 / r_a, 1.0 / r_j), np.minimum(1.0 / r_a, f_vj * f_vj))
        # J from the jerk the plan used there (a phase runs at the piece-wide J, which may be set
        # by another sample: lowering this sample's own J from its budget would take many rounds)
        j_used = np.abs(j[bad]) if self.jerk else np.zeros(idx.size)
        j_base = np.where(j_used > 0.0, np.minimum(j_used, self.budget.j_mm_s3[idx]), self.budget.j_mm_s3[idx])
        self.budget.lower(idx, self.budget.a_mm_s2[idx] * f_a, j_base / r_j)
        v_new = np.where(hold, np.inf, v * np.minimum(f_va, f_vj))
        np.minimum.at(self.v_lim, idx, v_new)
        won = self.v_lim[idx] == v_new  # (several points on one sample: the lowest wins)
        jerk_won = (f_vj < f_va)[won]
        self.reason[idx[won]] = np.where(jerk_won, LimitReason.CENTRIPETAL_JERK, LimitReason.CENTRIPETAL_ACCEL)
        self.axis[idx[won]] = np.where(jerk_won, ax_j[won], ax_a[won])
        self.rounds += 1
        return np.unique(idx)


class WorkingLimit:
    """The limits a planner plans under while the axis check may lower them: v_lim and why it
    binds (writable copies of the VelocityLimit's) and the path limits (the budget's own
    arrays).  ``limit()`` freezes them into the VelocityLimit the plan keeps."""

    def __init__(self, vl: VelocityLimit, budget: PathBudget):
        self.s_mm, self.line = vl.s_mm, vl.line
        self.v_mm_s, self.reason, self.axis = (np.array(x) for x in (vl.v_mm_s, vl.reason, vl.axis))
        self.a_path_mm_s2, self.j_path_mm_s3 = budget.a_mm_s2, budget.j_mm_s3

    def limit(self) -> VelocityLimit:
        return VelocityLimit(self.s_mm, self.v_mm_s, self.reason, self.axis, self.line,
                             self.a_path_mm_s2.copy(), self.j_path_mm_s3.copy())
