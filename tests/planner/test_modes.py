"""The split modes on NC programs through the machine model (controller.accel_split), against
closed forms: straight blocks and rapids get the whole axis limits in every mode, arcs run at one
speed, knees get a jerk cap in SOFT, the look-ahead brakes to rest over N short blocks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.ipo.setpoints import interpolate
from controller.nc import read_program
from controller.path import PathSettings, build_path
from controller.planner import LimitReason, PlannerLimits, Profile, path_samples, plan_feed
from controller.planner.scurve import scurve_reachable_speed_mm_s, scurve_rest_to_rest_time_s
from machine_models import load_machine

A, J = 1000.0, 5000.0
AXES = [f"axes.{a}.{k}={v}" for a in "xyz" for k, v in (("max_accel_mm_s2", A), ("max_jerk_mm_s3", J))]


def plan_program(text: str, overrides=(), profile=Profile.SOFT):
    machine = load_machine("kx10", list(overrides))
    prog = read_program(text=text)
    path = build_path(prog.blocks, PathSettings.from_machine(machine))
    samples = path_samples(path, machine)
    limits = PlannerLimits.from_machine(machine)
    return path, samples, limits, plan_feed(samples, limits, profile)


def setpoints(path, plan, limits):
    return interpolate(plan, lambda s: path.evaluate(s, 0)[0], limits.ipo_cycle_s)


@pytest.mark.parametrize("split", ["exact", "md20602"])
@pytest.mark.parametrize("ipo", [0.001, 0.002])
def test_line_and_rapid_take_the_whole_axis_limits(split, ipo):
    """100 mm G1 at F4800 and 200 mm G0 (500 mm/s), a = 1000, j = 5000 rest to rest: the
    closed-form jerk-limited time (1.503 s for the line) within 0.5 % + one IPO cycle, with the
    MD20602/MD20603 shares of kx10 (0.7) not applied on straight blocks."""
    over = AXES + [f"controller.accel_split={split}", f"controller.ipo_cycle_s={ipo}"]
    for text, length, feed in (("G1 X100 F4800\nM30\n", 100.0, 80.0), ("G0 X200\nM30\n", 200.0, 500.0)):
        _, _, limits, plan = plan_program(text, over)
        expected = scurve_rest_to_rest_time_s(length, feed, A, J)
        assert abs(plan.duration_s - expected) <= 0.005 * expected + ipo, (text, plan.duration_s, expected)
    assert scurve_rest_to_rest_time_s(100.0, 80.0, A, J) == pytest.approx(1.503, abs=5e-4)  # the number


def test_c_zero_is_the_documented_exemption():
    """MD20602 = 0 / MD20603 = 0 under "md20602": no reservation, named as exemption rules."""
    lim = PlannerLimits.from_machine(load_machine("kx10", ["controller.accel_split=md20602",
                                                           "controller.curv_effect_on_path_accel=0",
                                                           "controller.curv_effect_on_path_jerk=0"]))
    assert lim.exemption_rules == ("md20602_no_reservation", "md20603_no_reservation")
    assert lim.shares() == (1.0, 1.0, 1.0, 1.0)
    assert PlannerLimits.from_machine(load_machine("kx10")).exemption_rules == ()


def _zigzag(n_blocks: int, step_mm: float, turn_deg: float) -> str:
    """A G64 SOFT polyline of ``n_blocks`` blocks alternating ±turn_deg/2 about X (a knee at every joint)."""
    half = math.radians(turn_deg) / 2.0
    lines, x, y = ["G64 SOFT F4800"], 0.0, 0.0
    for i in range(n_blocks):
        ang = half if i % 2 == 0 else -half
        x, y = x + step_mm * math.cos(ang), y + step_mm * math.sin(ang)
        lines.append(f"G1 X{x:.6f} Y{y:.6f}")
    return "\n".join(lines + ["M30", ""])


@pytest.mark.parametrize("ipo", [0.001, 0.002])
def test_knee_jerk_cap_keeps_the_setpoint_jerk(ipo):
    """Dense G64 polyline in SOFT: at every knee v·|ΔT_i| <= J_trans,i·T_ipo² (KNEE_JERK), and the
    set-points' finite-difference jerk in the cycles around the knees stays within the path's
    own jerk plus the transition jerk (the jump's share is at most Δv/T², velocity_limit.py)."""
    path, samples, limits, plan = plan_program(_zigzag(400, 0.17, 2.0), [f"controller.ipo_cycle_s={ipo}"])
    knee = samples.knee_index
    assert knee.size > 300
    jump = np.abs(samples.knee_dir_out - samples.knee_dir_in)
    j_trans = np.asarray(limits.transition_jerk_mm_s3)
    cap = np.min(j_trans * ipo**2 / np.where(jump > 0, jump, np.nan), axis=1, initial=np.inf, where=jump > 0)
    vl = plan.limit
    assert np.all(vl.v_mm_s[knee] <= cap * (1 + 1e-9))
    assert np.mean(vl.reason[knee] == LimitReason.KNEE_JERK) > 0.9  # 2° knees: the jerk cap binds, not MD32310
    traj = setpoints(path, plan, limits)
    jerk = np.abs(traj.jerk_mm_s3)
    inner = (traj.s_mm > 1.0) & (traj.s_mm < samples.length_mm - 1.0)
    allowed = np.asarray(limits.j_max_mm_s3) + j_trans
    assert np.max(jerk[inner] / allowed) <= 1.005
    # without the cap (BRISK's rule alone) the same knees pass faster than the jerk allows
    assert np.all(cap < limits.max_accel_ovl_factor * limits.a_max_mm_s2[0] * ipo / np.max(jump, axis=1))


def test_arc_runs_at_one_speed():
    """A G3 full circle between two tangent lines on kx10: mid-arc feed within 1 % of
    min(F, √(a·R), (j·R²)^(1/3)) in the per-axis form (the cap is its minimum over the circle,
    where one axis carries the whole K or Q), ripple inside the block below 0.1 %; the axes
    within their limits inside the block."""
    radius, feed = 5.0, 150.0  # (j·R²)^(1/3) = 107.7 mm/s binds; the transition jerk does not
    text = (f"G17 G64 SOFT\nG1 X-20 Y-{radius} F{feed * 60}\nG1 X0\nG3 X0 Y-{radius} I0 J{radius}\n"
            f"G1 X20\nM30\n")
    path, samples, limits, plan = plan_program(text, ["controller.ipo_cycle_s=0.001"]
                                               + [f"axes.{a}.transition_jerk_mm_s3=5e6" for a in "xyz"])
    a, j = limits.a_max_mm_s2[0], limits.j_max_mm_s3[0]
    cap = min(feed, math.sqrt(a * radius), (j * radius**2) ** (1.0 / 3.0))
    assert cap == pytest.approx(107.72, abs=0.01)
    arc = np.flatnonzero(samples.arc_id >= 0)
    s0, s1 = samples.s_mm[arc[0]], samples.s_mm[arc[-1]]
    t = np.linspace(0.0, plan.duration_s, 400_001)
    s, v, _, _ = plan.sample(t)
    mid = (s > s0 + 0.25 * (s1 - s0)) & (s < s1 - 0.25 * (s1 - s0))
    assert np.median(v[mid]) == pytest.approx(cap, rel=0.01)
    assert (np.max(v[mid]) - np.min(v[mid])) / np.max(v[mid]) < 1e-3
    traj = setpoints(path, plan, limits)
    inside = (traj.s_mm > s0 + 1.0) & (traj.s_mm < s1 - 1.0)  # the curvature jumps at both ends: MD32432
    assert np.max(np.abs(traj.jerk_mm_s3[inside]) / np.asarray(limits.j_max_mm_s3)) <= 1.005
    assert np.max(np.abs(traj.acc_mm_s2[inside]) / np.asarray(limits.a_max_mm_s2)) <= 1.005


@pytest.mark.parametrize("n_blocks", [5, 20])
def test_lookahead_brakes_to_rest_over_n_short_blocks(n_blocks):
    """Straight 0.1 mm blocks on kx10 (exact mode, the whole limits) with a buffer of N blocks:
    the lowest speed mid-path is the jerk-limited rest-to-rest braking speed over N - 1 blocks
    (from (v, a = 0) to rest), within 5 %."""
    block = 0.1
    text = "G64 SOFT F4800\n" + "".join(f"G1 X{(i + 1) * block:.4f}\n" for i in range(400)) + "M30\n"
    _, samples, limits, plan = plan_program(text, [f"controller.lookahead_blocks={n_blocks}"])
    a = min(limits.a_max_mm_s2[0], 1e300)
    j = min(limits.j_max_mm_s3[0], limits.max_path_jerk_mm_s3)
    v_lo = float(scurve_reachable_speed_mm_s(0.0, (n_blocks - 1) * block, a, j))
    # an independent form of the same speed: short braking (a not reached) takes 2·√(v/j) at the
    # mean speed v/2, so d = v^(3/2)/√j and v = (d·√j)^(2/3)
    d = (n_blocks - 1) * block
    if (d * math.sqrt(j)) ** (2.0 / 3.0) <= a * a / j:
        assert v_lo == pytest.approx((d * math.sqrt(j)) ** (2.0 / 3.0), rel=1e-9)
    t = np.linspace(0.0, plan.duration_s, 200_001)
    s, v, _, _ = plan.sample(t)
    mid = (s > 10.0) & (s < 30.0)
    assert np.min(v[mid]) == pytest.approx(v_lo, rel=0.05)
    assert np.all(plan.limit.reason[(samples.s_mm > 10.0) & (samples.s_mm < 30.0)] == LimitReason.LOOKAHEAD)
