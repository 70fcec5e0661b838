"""Limit checks on set-points: known excesses are found, every cycle is judged by its rule (or
by none), the limit use is the largest ratio, chunking changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

import controller.ipo.limits as limits_module
from controller.ipo.limits import (
    AXIS_LIMIT, BRISK_RULE, KNEE_RULE, NO_TRANSITION_RULE, REL_TOL, RULES, TRANSITION_RULE, LimitChecker,
    check_limits, in_windows, limit_report,
)
from controller.ipo.setpoints import Trajectory
from controller.planner import PlannerLimits, Profile
from tests.support.analytic_paths import AnalyticPath, Line

T = 0.001


def trajectory(pos: np.ndarray, line=None) -> Trajectory:
    n = len(pos)
    t = np.arange(n) * T
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
    zero = np.zeros(n)
    return Trajectory(T, t, s, zero, zero, zero, np.full(n, 7) if line is None else line, pos)


def differences(pos: np.ndarray) -> list[np.ndarray]:
    """|velocity|, |acceleration|, |jerk| (C, 3) by backward differences, at rest before t = 0
    (written out here, independently of the set-point code)."""
    x = np.vstack([np.repeat(pos[:1], 3, axis=0), pos])
    out = []
    for order in (1, 2, 3):
        d = x.copy()
        for _ in range(order):
            d = (d[1:] - d[:-1]) / T
        out.append(np.abs(d[-len(pos):]))
    return out


def corner(v_mm_s: float, n: int = 500) -> tuple[Trajectory, float]:
    """A 90° corner (+x, then +y) at a constant v: the velocity turns within one cycle."""
    leg = np.arange(1, n + 1) * v_mm_s * T
    pos = np.vstack([np.zeros((1, 3)), np.column_stack([leg, 0 * leg, 0 * leg]),
                     np.column_stack([np.full(n, leg[-1]), leg, 0 * leg])])
    traj = trajectory(pos)
    return traj, float(traj.s_mm[n])


def test_a_constant_acceleration_twice_the_limit_is_reported_on_its_axis():
    t = np.arange(2000) * T
    pos = np.column_stack([0.5 * 2000.0 * t**2, np.zeros_like(t), np.zeros_like(t)])  # a = 2000 mm/s²
    report = limit_report(trajectory(pos), (1e6,) * 3, (1000.0,) * 3, (1e9,) * 3, 1.2)
    (acc,) = [v for v in report.violations if v.quantity == "acceleration"]
    assert acc.axis == "x" and acc.value == pytest.approx(2000.0, rel=1e-6) and acc.limit == 1000.0
    assert acc.rule == AXIS_LIMIT and acc.line == 7
    expected = int(np.count_nonzero(differences(pos)[1][:, 0] > 1000.0 * (1 + REL_TOL)))
    assert acc.cycles == expected >= 1990 and report.violation_cycles == expected
    assert report.exemptions == ()  # no knee, SOFT without curvature jumps: no rule in force
    assert report.use_of("acceleration").ratio == pytest.approx(2.0, rel=1e-6)


def test_a_cycle_over_on_two_axes_counts_once():
    t = np.arange(500) * T
    x = 0.5 * 2000.0 * t**2
    pos = np.column_stack([x, x, np.zeros_like(t)])  # a = 2000 mm/s² on x and on y
    report = limit_report(trajectory(pos), (1e6,) * 3, (1000.0,) * 3, (1e9,) * 3, 1.2)
    acc = [v for v in report.violations if v.quantity == "acceleration"]
    assert [v.axis for v in acc] == ["x", "y"] and acc[0].cycles == acc[1].cycles
    assert report.violation_cycles == acc[0].cycles


def test_axis_limit_use_is_the_largest_ratio_over_every_cycle_and_axis_with_where():
    rng = np.random.default_rng(3)
    pos = np.cumsum(np.cumsum(rng.normal(size=(3000, 3)) * 1e-3, axis=0), axis=0)
    lines = np.arange(3000) // 10
    v_max, a_max, j_max = np.array([50.0, 60.0, 70.0]), np.array([300.0, 200.0, 400.0]), np.array([1e5, 2e5, 3e5])
    traj = trajectory(pos, lines)
    knees = traj.s_mm[[100, 1000]]  # rules change the judgement, never the use
    report = limit_report(traj, v_max, a_max, j_max, 1.2, knees, transition_jerk=(1e6,) * 3)
    for q, d, lim in zip(("velocity", "acceleration", "jerk"), differences(pos), (v_max, a_max, j_max)):
        ratio = d / lim
        row, axis = np.unravel_index(np.argmax(ratio), ratio.shape)
        use = report.use_of(q)
        assert use.ratio == pytest.approx(ratio.max(), rel=1e-9)
        assert (use.axis, use.t_s, use.line) == ("xyz"[axis], traj.t_s[row], lines[row])


def test_a_knee_velocity_jump_within_the_rule_is_an_exemption_and_beyond_it_a_violation():
    v = 10.0  # the velocity jumps by 10·√2 mm/s in one cycle: 10 mm/s² ... on each axis
    traj, knee_s = corner(v)
    need = v / T  # |Δv_i| / T on x and y: 10,000 mm/s²
    a_max = need / 2.2 * 1.01  # within (1 + f)·a_max with f = 1.2, above a_max
    args = ((1e3,) * 3, (a_max,) * 3, (1e12,) * 3, 1.2)
    over = int(np.count_nonzero(differences(traj.pos_mm)[1].max(axis=1) > a_max * (1 + REL_TOL)))
    assert over >= 1
    # (the start from rest to 10 mm/s is a velocity jump too: judged by the same rule here)
    report = limit_report(traj, *args, knee_s_mm=[0.0, knee_s])
    assert report.exemption_counts == {KNEE_RULE: over, NO_TRANSITION_RULE: 0} and report.violation_cycles == 0
    assert not [x for x in report.violations if x.quantity == "acceleration"]
    # without the knees the same cycles are violations of the axis limit
    plain = limit_report(traj, *args)
    assert plain.violation_cycles == over and {x.rule for x in plain.violations} == {AXIS_LIMIT}
    # beyond (1 + f)·a_max: a violation judged against the rule's allowance
    tight = limit_report(traj, (1e3,) * 3, (need / 2.2 / 1.01,) * 3, (1e12,) * 3, 1.2, [0.0, knee_s])
    acc = [x for x in tight.violations if x.quantity == "acceleration"]
    assert acc and all(x.rule == KNEE_RULE and x.limit == pytest.approx(2.2 * need / 2.2 / 1.01) for x in acc)


def test_knee_jerk_is_judged_against_the_transition_jerk():
    v = 10.0
    traj, knee_s = corner(v)
    j_max, a_max = 1e5, 1e6  # the acceleration is within its limit: only the jerk is judged
    jerk = differences(traj.pos_mm)[2]
    worst = jerk.max()  # the velocity jump's jerk, ~ v / T²
    over = jerk.max(axis=1) > j_max * (1 + REL_TOL)
    assert worst > 10 * j_max and over.any()
    args = ((1e3,) * 3, (a_max,) * 3, (j_max,) * 3, 1.2, [0.0, knee_s])  # (the start is a jump too)
    # J_trans large enough: every cycle over j_max is exempt by MD32432
    loose = limit_report(traj, *args, transition_jerk=(worst,) * 3)
    assert loose.violation_cycles == 0
    assert loose.exemption_counts == {KNEE_RULE: 0, TRANSITION_RULE: int(np.count_nonzero(over))}
    # J_trans too small: those above j_max + J are violations of the rule, the others exempt
    small = worst / 4
    beyond = jerk.max(axis=1) > (j_max + small) * (1 + REL_TOL)
    tight = limit_report(traj, *args, transition_jerk=(small,) * 3)
    assert tight.violation_cycles == int(np.count_nonzero(beyond)) > 0
    assert tight.exemption_counts[TRANSITION_RULE] == int(np.count_nonzero(over & ~beyond))
    assert {x.rule for x in tight.violations} == {TRANSITION_RULE}
    assert all(x.limit == pytest.approx(j_max + small) for x in tight.violations)
    # no transition jerk on the machine: counted, not bounded
    none = limit_report(traj, *args)
    assert none.violation_cycles == 0 and none.exemption_counts[NO_TRANSITION_RULE] == int(np.count_nonzero(over))
    # BRISK: no jerk limit at all
    brisk = limit_report(traj, *args, jerk_limited=False, transition_jerk=(small,) * 3)
    assert brisk.violation_cycles == 0 and brisk.exemption_counts == {KNEE_RULE: 0,
                                                                      BRISK_RULE: int(np.count_nonzero(over))}
    assert brisk.use_of("jerk").ratio == pytest.approx(worst / j_max, rel=1e-9)  # the use is still reported


def test_an_axis_without_a_transition_jerk_is_counted_by_its_own_rule():
    traj, knee_s = corner(10.0)
    report = limit_report(traj, (1e3,) * 3, (1e6,) * 3, (1e5,) * 3, 1.2, [0.0, knee_s],
                          transition_jerk=(1e12, np.inf, 1e12))
    counts = report.exemption_counts
    assert counts[TRANSITION_RULE] > 0 and counts[NO_TRANSITION_RULE] > 0 and report.violation_cycles == 0


def window_rows(index, rows, before, after):
    return np.array([any(c - before <= r < c + after for c in index) for r in rows], dtype=bool)


def test_in_windows_equals_a_loop_over_the_windows():
    rng = np.random.default_rng(4)
    for _ in range(300):
        index = np.sort(rng.integers(0, 100, size=int(rng.integers(0, 12))))
        rows = rng.integers(-10, 110, size=int(rng.integers(0, 40)))
        before, after = int(rng.integers(0, 3)), int(rng.integers(1, 5))
        np.testing.assert_array_equal(in_windows(index, rows, before, after),
                                      window_rows(index, rows, before, after))


def reference_counts(traj, v_max, a_max, j_max, f, knees, jumps, jerk_limited, transition):
    """The judgement of every cycle, one cycle at a time (the rules of the module docstring)."""
    n = traj.t_s.size
    first = lambda pts: [int(np.searchsorted(traj.s_mm, p)) for p in pts]  # first row with s >= point
    knee_c, trans_c = first(knees), first(sorted(list(knees) + list(jumps)))
    d = differences(traj.pos_mm)
    violated, exempt = set(), {}
    for r in range(n):
        at_knee = any(c - 1 <= r < c + 3 for c in knee_c)
        at_trans = any(c - 1 <= r < c + 4 for c in trans_c)
        for q, lim in enumerate((v_max, a_max, j_max)):
            for i in range(3):
                ratio = d[q][r, i] / lim[i]
                if ratio <= 1 + REL_TOL:
                    continue
                rule, allow = None, 1.0
                if q == 1 and knees:
                    rule, allow = KNEE_RULE, (1 + f if at_knee else 1.0)
                elif q == 2 and not jerk_limited:
                    rule, allow = BRISK_RULE, np.inf
                elif q == 2 and trans_c:
                    rule = TRANSITION_RULE if np.isfinite(transition[i]) else NO_TRANSITION_RULE
                    allow = (lim[i] + transition[i]) / lim[i] if at_trans else 1.0
                if ratio / allow > 1 + REL_TOL:
                    violated.add(r)
                elif allow > 1.0:
                    exempt.setdefault(rule, set()).add(r)
    return len(violated), {k: len(v) for k, v in exempt.items()}


@pytest.mark.parametrize("seed", range(6))
def test_the_counts_equal_a_cycle_by_cycle_judgement(seed):
    rng = np.random.default_rng(seed)
    pos = np.cumsum(np.cumsum(rng.normal(size=(400, 3)) * 2e-3, axis=0), axis=0)
    traj = trajectory(pos)
    s = traj.s_mm
    knees = sorted(s[rng.integers(0, 400, size=int(rng.integers(0, 8)))] + 1e-9)
    jumps = sorted(s[rng.integers(0, 400, size=int(rng.integers(0, 5)))] + 1e-9)
    d = differences(pos)
    # limits near the median of each quantity, so that every class of cycle occurs
    v_max, a_max, j_max = (np.median(x, axis=0) * 1.5 for x in d)
    transition = (np.array([1.0, np.inf, 3.0]) * j_max) if seed % 3 else None
    jerk_limited = seed != 4
    report = limit_report(traj, v_max, a_max, j_max, 1.2, knees, jumps, jerk_limited, transition)
    violated, exempt = reference_counts(traj, v_max, a_max, j_max, 1.2, knees, jumps, jerk_limited,
                                        np.full(3, np.inf) if transition is None else transition)
    assert report.violation_cycles == violated > 0
    counts = report.exemption_counts
    assert {k: v for k, v in counts.items() if v} == exempt and set(counts) <= set(RULES)


def wiggle(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(np.cumsum(rng.normal(size=(n, 3)) * 2e-3, axis=0), axis=0)


def test_chunking_gives_the_same_report(monkeypatch):
    pos = wiggle(3000, seed=5)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
    zero = np.zeros(s.size)
    traj = Trajectory(T, np.arange(s.size) * T, s, zero, zero, zero, np.arange(s.size), pos)
    knees = s[[0, 99, 100, 101, 255, 256, 1999]] + 1e-12  # first cycles on and around the chunk edges
    args = ((5.0,) * 3, (40.0,) * 3, (3e3,) * 3, 1.2, knees, s[[500, 511, 512]])
    for transition in (None, (2e3, np.inf, 1e4)):
        whole = limit_report(traj, *args, transition_jerk=transition)
        assert whole.violations and whole.violation_cycles and any(n for _, n in whole.exemptions)
        for size in (1, 3, 100, 256, 4000):
            checker = LimitChecker(*args, transition_jerk=transition)
            for chunk in traj.chunks(size):
                checker.update(chunk)
            assert checker.report() == whole, size
        monkeypatch.setattr(limits_module, "CHUNK", 333)
        assert limit_report(traj, *args, transition_jerk=transition) == whole
        assert check_limits(traj, *args, transition_jerk=transition) == whole.violations
        monkeypatch.undo()


def test_checker_for_a_plan_takes_its_limits_knees_and_jumps_and_limits_jerk_for_soft_only():
    samples = AnalyticPath([Line((0, 0, 0), (5.0, 0, 0)), Line((5.0, 0, 0), (5.0, 5.0, 0))]).samples(
        50.0, ds_mm=0.05, block_mm=0.5)
    limits = PlannerLimits(v_max_mm_s=(100.0, 200.0, 300.0), a_max_mm_s2=(1e3, 2e3, 3e3), j_max_mm_s3=(1e5,) * 3,
                           max_path_jerk_mm_s3=1e5, max_accel_ovl_factor=1.5, transition_jerk_mm_s3=(7e4,) * 3)
    soft = LimitChecker.for_plan(limits, samples, Profile.SOFT)
    np.testing.assert_array_equal(soft.limits["velocity"], [100.0, 200.0, 300.0])
    np.testing.assert_array_equal(soft.limits["acceleration"], [1e3, 2e3, 3e3])
    assert soft.ovl_factor == 1.5 and soft.jerk_limited
    np.testing.assert_array_equal(soft.knees, samples.knee_s_mm)
    np.testing.assert_array_equal(soft.transition, [7e4] * 3)
    assert soft.rules == (KNEE_RULE, TRANSITION_RULE)
    brisk = LimitChecker.for_plan(limits, samples, Profile.BRISK)
    assert not brisk.jerk_limited and brisk.rules == (KNEE_RULE, BRISK_RULE)
