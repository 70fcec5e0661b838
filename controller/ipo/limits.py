"""Limit checks on the commanded set-points: what a drive would be asked to do beyond its limits.

Per axis, the set-points' backward finite differences at the IPO cycle (velocity,
acceleration, jerk: :meth:`controller.ipo.setpoints.SetpointChunk.derivatives_t`) are
compared with the machine's axis limits (MD32000, MD32300, MD32431).  One pass over
**every** IPO cycle gives three things, from the same ratios |value| / limit:

* the **limit use** (:class:`LimitUse`): the largest ratio of each quantity over every cycle
  and axis, with no exception (knees and curvature jumps included), and where it occurs;
* the **violations**: cycles where a ratio exceeds ``1 + REL_TOL`` (0.5 %: finite differences
  of a sampled S-curve overshoot the continuous values slightly) and no machine rule allows it;
* the **exemptions**: cycles above ``1 + REL_TOL`` that a documented machine rule allows,
  counted per rule.  A cycle beyond even its rule's allowance (with the same 0.5 %) is a
  violation, judged against that allowance.

The rules (``RULES``), as on the real controller:

``knee_MD32310``
    At a knee (a non-tangent joint in G64) the knee rule lets the axis velocity jump by
    ``max_accel_ovl_factor · a_max · T_ipo`` in one cycle (MD32310 MAX_ACCEL_OVL_FACTOR), so
    the cycles around a knee (``KNEE_WINDOW``) may reach ``(1 + f) · a_max`` in acceleration.
``transition_jerk_MD32432``
    SOFT: the cycles around a knee or a curvature jump (``JERK_WINDOW``) may reach
    ``j_max,i + J_trans,i`` in jerk on an axis with a transition jerk J_trans (MD32432
    PATH_TRANS_JERK_LIM, ``axes.<a>.transition_jerk_mm_s3``): at a curvature jump the
    centripetal acceleration v²·κ steps within one cycle (the step's share of a finite
    difference is at most ¾·Δa/T, the path's own jerk adds to it); at a knee the velocity
    jump of the knee rule does the same.  Knee jerk is judged by this rule: it is not exempt.
``no_transition_jerk_limit``
    SOFT: on an axis without a transition jerk in the machine model, nothing limits the jerk
    of those cycles; it is counted here, not bounded.
``brisk_no_jerk_limit``
    BRISK: the path acceleration steps (no jerk limit by definition), so the jerk of every
    cycle is counted here, not bounded; velocity and acceleration are judged as in SOFT.

Counts are IPO cycles: a cycle counts once in ``violation_cycles`` if any axis and quantity
of it is a violation, and once under a rule if any axis and quantity of it is exempt by that
rule (so a cycle exempt on x and violating on y counts in both).  ``violations`` (the details)
has one entry per (axis, quantity) with a violation: its worst cycle (largest ratio to the
allowance it was judged against), the rule of that allowance (``AXIS_LIMIT`` without one) and
its number of violating cycles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.planner.types import PathSamples, PlannerLimits, Profile

#: Relative tolerance of the checks (finite differences of a sampled S-curve overshoot slightly).
REL_TOL = 0.005
#: Rows per chunk of :func:`check_limits`.
CHUNK = 1 << 20
#: The judged quantities, in the order of ``SetpointChunk.derivatives_t()``.
QUANTITIES = ("velocity", "acceleration", "jerk")

#: "Rule" of a cycle that no machine rule covers: judged against the axis limit itself.
AXIS_LIMIT = "axis_limit"
KNEE_RULE = "knee_MD32310"
TRANSITION_RULE = "transition_jerk_MD32432"
NO_TRANSITION_RULE = "no_transition_jerk_limit"
BRISK_RULE = "brisk_no_jerk_limit"
#: Every rule an exemption can be counted by (module docstring), e.g. for ``vcnc simulate --allow``.
RULES = (KNEE_RULE, TRANSITION_RULE, NO_TRANSITION_RULE, BRISK_RULE)


@dataclass(frozen=True, slots=True)
class LimitViolation:
    """The worst excess of one quantity on one axis (and how many cycles exceed).

    ``value``: worst |value| (mm/s, mm/s², mm/s³); ``limit``: the allowance it is judged
    against (the axis limit, or the allowance of ``rule``); ``cycles``: the cycles of this axis
    and quantity that violate; ``t_s``, ``line``: time and NC line of the worst one.
    """

    axis: str  # "x", "y", "z"
    quantity: str  # "velocity", "acceleration", "jerk"
    value: float
    limit: float
    cycles: int
    t_s: float
    line: int
    rule: str = AXIS_LIMIT

    def to_dict(self) -> dict:
        return {"axis": self.axis, "quantity": self.quantity, "value": self.value, "limit": self.limit,
                "cycles": self.cycles, "t_s": self.t_s, "line": self.line, "rule": self.rule}


@dataclass(frozen=True, slots=True)
class LimitUse:
    """The largest |value| / axis limit of one quantity over every cycle and axis (no rule
    applied), and the axis ("x", "y", "z"; "" before any cycle), time (s) and NC line of it."""

    quantity: str
    ratio: float
    axis: str
    t_s: float
    line: int

    def where(self) -> dict:
        """``{"axis", "t_s", "line"}`` (``metrics.json`` ``axis_limit_use_at``)."""
        return {"axis": self.axis, "t_s": self.t_s, "line": self.line}


@dataclass(frozen=True, slots=True, eq=True)
class LimitReport:
    """What the limit checks found over every cycle fed (module docstring).

    Attributes
    ----------
    violations : tuple of LimitViolation
        One per (axis, quantity) with a violation.
    violation_cycles : int
        IPO cycles with a violation on any axis and quantity.
    exemptions : tuple of (rule, cycles)
        Per rule in force in the run (``RULES`` order), the IPO cycles it exempted.
    use : tuple of LimitUse
        One per quantity of ``QUANTITIES``.
    """

    violations: tuple[LimitViolation, ...] = ()
    violation_cycles: int = 0
    exemptions: tuple[tuple[str, int], ...] = ()
    use: tuple[LimitUse, ...] = field(default_factory=lambda: tuple(LimitUse(q, 0.0, "", 0.0, 0)
                                                                    for q in QUANTITIES))

    @property
    def exemption_counts(self) -> dict[str, int]:
        """``{rule: cycles}`` (``metrics.json`` ``limit_exemptions``)."""
        return dict(self.exemptions)

    def use_of(self, quantity: str) -> LimitUse:
        return self.use[QUANTITIES.index(quantity)]


def in_windows(index: np.ndarray, rows: np.ndarray, before: int, after: int) -> np.ndarray:
    """For each row of ``rows``: is it within [c − before, c + after) of some c in ``index``?

    ``index`` sorted (global first cycles), ``rows`` any global rows; all windows have the same
    length, so the window of the last c <= row + before reaches furthest.
    """
    if index.size == 0:
        return np.zeros(rows.shape, dtype=bool)
    j = np.searchsorted(index, rows + before, side="right") - 1
    return (j >= 0) & (rows < index[np.maximum(j, 0)] + after)


class LimitChecker:
    """The limit checks fed chunk by chunk (:class:`controller.ipo.setpoints.SetpointChunk`),
    in order; :meth:`report` gives the :class:`LimitReport` of everything fed, :meth:`result`
    its violations.

    Parameters are those of :func:`check_limits` (without the trajectory).
    """

    #: cycles around the first cycle c at or after a knee: [c − 1, c + 3) may use the knee
    #: rule's (1 + f)·a_max; the jerk of [c − 1, c + 4) around knees and curvature jumps is
    #: judged by the transition-jerk rules (the velocity or acceleration step shows in the
    #: first, second and third differences of the cycles c … c + 3)
    KNEE_WINDOW, JERK_WINDOW = (1, 3), (1, 4)

    def __init__(self, v_max, a_max, j_max, ovl_factor: float, knee_s_mm=(), jump_s_mm=(),
                 jerk_limited: bool = True, transition_jerk=None) -> None:
        self.limits = {"velocity": np.asarray(v_max, float), "acceleration": np.asarray(a_max, float),
                       "jerk": np.asarray(j_max, float)}
        self.ovl_factor = float(ovl_factor)
        self.knees = np.sort(np.asarray(knee_s_mm, dtype=float))
        jumps = np.sort(np.asarray(jump_s_mm, dtype=float))
        self.transition = (np.full(3, np.inf) if transition_jerk is None
                           else np.asarray(transition_jerk, dtype=float).copy())
        self.transition_points = np.sort(np.concatenate([self.knees, jumps]))
        self.jerk_limited = bool(jerk_limited)
        # per axis: the allowance factor on j_max at knees and jumps, and its rule
        self.jerk_allowance = np.where(np.isfinite(self.transition),
                                       (self.limits["jerk"] + self.transition) / self.limits["jerk"], np.inf)
        self.jerk_rule = tuple(TRANSITION_RULE if np.isfinite(x) else NO_TRANSITION_RULE for x in self.transition)
        rules = []
        if self.knees.size:
            rules.append(KNEE_RULE)
        if not self.jerk_limited:
            rules.append(BRISK_RULE)
        elif self.transition_points.size:
            rules += sorted(set(self.jerk_rule), key=RULES.index)
        self.rules = tuple(rules)
        # per (quantity, axis): worst judged ratio, its time, line, allowance and rule; violating cycles
        self.worst = {(q, i): (0.0, 0.0, 0, 0.0, AXIS_LIMIT, 0) for q in QUANTITIES for i in range(3)}
        self.use = {q: LimitUse(q, 0.0, "", 0.0, 0) for q in QUANTITIES}
        self.violation_cycles = 0
        self.exempt_cycles = dict.fromkeys(self.rules, 0)
        self.s_last: float | None = None  # s of the last row fed
        self.recent = {"knee": np.zeros(0, np.int64), "transition": np.zeros(0, np.int64)}

    @classmethod
    def for_plan(cls, limits: PlannerLimits, samples: PathSamples, profile: Profile) -> "LimitChecker":
        """The checks of a planned run: the axis limits and the knee factor of ``limits``, the
        knees and curvature jumps of ``samples``, the jerk limited for SOFT only (BRISK has no
        jerk limit), the transition jerk if the machine has one."""
        return cls(limits.v_max_mm_s, limits.a_max_mm_s2, limits.j_max_mm_s3, limits.max_accel_ovl_factor,
                   samples.knee_s_mm, samples.jump_s_mm, jerk_limited=profile is Profile.SOFT,
                   transition_jerk=limits.transition_jerk_mm_s3)

    def _first_cycles(self, name: str, points: np.ndarray, s: np.ndarray, next_s: float, lo: int,
                      reach: int) -> np.ndarray:
        """Global first cycles c (first row with s ≥ point), sorted, of the points met in this
        chunk or at the next row (whose window opens here), plus those of earlier chunks whose
        window still reaches into this one."""
        end = s[-1] if np.isnan(next_s) else next_s
        first = points <= end if self.s_last is None else (points > self.s_last) & (points <= end)
        new = lo + np.searchsorted(s, points[first])  # lo + len(s) for the next row
        index = np.concatenate([self.recent[name], new])
        self.recent[name] = index[index + reach > lo + s.size]
        return index

    def update(self, chunk, derivatives=None) -> None:
        """Judge the rows of one SetpointChunk (``derivatives``: its ``derivatives_t()`` if the
        caller has them already)."""
        rows = chunk.rows
        s, lo = rows.s_mm, chunk.start
        n = s.size
        if n == 0:
            return
        nxt = chunk.next_s_mm
        knee_first = self._first_cycles("knee", self.knees, s, nxt, lo, self.KNEE_WINDOW[1])
        trans_first = self._first_cycles("transition", self.transition_points, s, nxt, lo, self.JERK_WINDOW[1])
        self.s_last = float(s[-1] if np.isnan(nxt) else nxt)
        values = chunk.derivatives_t() if derivatives is None else derivatives
        buf = np.empty(n)
        marked: dict[str | None, np.ndarray] = {}  # rows violated (key None) or exempt by a rule

        def mark(key: str | None, rows: np.ndarray) -> None:
            if key not in marked:
                marked[key] = np.zeros(n, dtype=bool)
            marked[key][rows] = True

        for quantity, value in zip(QUANTITIES, values):
            limits = self.limits[quantity]
            for i in range(3):
                np.abs(value[i], out=buf)
                k = int(buf.argmax())
                top = float(buf[k]) / float(limits[i])
                if top > self.use[quantity].ratio:
                    self.use[quantity] = LimitUse(quantity, top, "xyz"[i], float(rows.t_s[k]), int(rows.line[k]))
                if top <= 1.0 + REL_TOL:  # (most chunks: nothing above the limit)
                    continue
                over = np.flatnonzero(buf > (1.0 + REL_TOL) * limits[i])
                ratio = buf[over] / limits[i]
                allowance, rule = self._allowance(quantity, i, lo + over, knee_first, trans_first)
                judged = ratio / allowance
                bad = judged > 1.0 + REL_TOL
                if rule is not None:
                    mark(rule, over[~bad & (allowance > 1.0)])
                if not bad.any():
                    continue
                mark(None, over[bad])
                best, t_s, line, lim, why, count = self.worst[(quantity, i)]
                count += int(np.count_nonzero(bad))
                m = int(np.argmax(np.where(bad, judged, -1.0)))
                if judged[m] > best:
                    r = over[m]
                    best, t_s, line = float(judged[m]), float(rows.t_s[r]), int(rows.line[r])
                    lim = float(limits[i] * allowance[m])
                    why = AXIS_LIMIT if allowance[m] == 1.0 else rule
                self.worst[(quantity, i)] = (best, t_s, line, lim, why, count)
        for key, rows_marked in marked.items():  # each cycle once, whatever its axes and quantities
            if key is None:
                self.violation_cycles += int(np.count_nonzero(rows_marked))
            else:
                self.exempt_cycles[key] += int(np.count_nonzero(rows_marked))

    def _allowance(self, quantity: str, i: int, rows: np.ndarray, knee_first: np.ndarray,
                   trans_first: np.ndarray) -> tuple[np.ndarray, str | None]:
        """The allowance (a factor on the axis limit, per row of ``rows``: 1 without a rule, inf
        for a rule that does not bound) of ``quantity`` on axis i at the global ``rows``, and the
        rule that gives it there (None: no rule can apply to this quantity and axis)."""
        ones = np.ones(rows.size)
        if quantity == "acceleration" and self.knees.size:
            at = in_windows(knee_first, rows, *self.KNEE_WINDOW)
            return np.where(at, 1.0 + self.ovl_factor, 1.0), KNEE_RULE
        if quantity == "jerk":
            if not self.jerk_limited:
                return np.full(rows.size, np.inf), BRISK_RULE
            if self.transition_points.size:
                at = in_windows(trans_first, rows, *self.JERK_WINDOW)
                return np.where(at, self.jerk_allowance[i], 1.0), self.jerk_rule[i]
        return ones, None

    def result(self) -> tuple[LimitViolation, ...]:
        """The violations of everything fed (one per (axis, quantity) with a violation)."""
        out: list[LimitViolation] = []
        for quantity in QUANTITIES:
            for i, axis in enumerate("xyz"):
                best, t_s, line, lim, why, count = self.worst[(quantity, i)]
                if count:
                    out.append(LimitViolation(axis, quantity, best * lim, lim, count, t_s, line, why))
        return tuple(out)

    def report(self) -> LimitReport:
        """Violations, exemptions per rule and the limit use of everything fed."""
        return LimitReport(self.result(), self.violation_cycles,
                           tuple((r, self.exempt_cycles[r]) for r in self.rules),
                           tuple(self.use[q] for q in QUANTITIES))


def limit_report(traj, v_max, a_max, j_max, ovl_factor: float, knee_s_mm=(), jump_s_mm=(),
                 jerk_limited: bool = True, transition_jerk=None) -> LimitReport:
    """The limit checks of a whole trajectory (module docstring).

    Parameters
    ----------
    traj : Trajectory
        Set-points, every IPO cycle: ``pos_mm`` (C, 3), ``s_mm``, ``t_s``, ``line`` (C,).
    v_max, a_max, j_max : array-like, shape (3,)
        Axis limits, mm/s, mm/s², mm/s³.
    ovl_factor : float
        Knee rule factor f (MD32310).
    knee_s_mm, jump_s_mm : array-like
        s of knees and of curvature jumps, mm.
    jerk_limited : bool
        False for BRISK (no jerk limit: rule ``brisk_no_jerk_limit``).
    transition_jerk : array-like, shape (3,), optional
        J_trans per axis, mm/s³ (MD32432; inf on an axis without one); None: no axis has one.
    """
    checker = LimitChecker(v_max, a_max, j_max, ovl_factor, knee_s_mm, jump_s_mm, jerk_limited, transition_jerk)
    for chunk in traj.chunks(CHUNK):
        checker.update(chunk)
    return checker.report()


def check_limits(traj, *args, **kwargs) -> tuple[LimitViolation, ...]:
    """The violations of :func:`limit_report` (same parameters)."""
    return limit_report(traj, *args, **kwargs).violations
