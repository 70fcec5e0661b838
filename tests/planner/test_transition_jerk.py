"""Curvature jumps (line -> arc): the transition jerk J (MD32432-like) caps the speed there to
v²·|ΔK| <= J·T_ipo, and the set-points' jerk there stays within j_max + J."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.nc import read_program
from controller.planner import LimitReason
from controller.simulate import simulate
import dataclasses
from machine_models import load_machine
from controller.planner.velocity_limit import knee_jerk_cap

# a line along +x, then a quarter circle of R = 5 mm tangent to it (centre (20, 5)), then a line
PROGRAM = "G1 X20 F4800\nG3 X25 Y5 CR=5\nG1 Y30\nM30"


def run(*overrides):
    prog = read_program("t.mpf", text=PROGRAM, dialect="sinumerik")
    return simulate(prog, "kx10", overrides=overrides)


def test_speed_at_the_jump_is_the_closed_form_cap_and_the_jerk_stays_within_the_transition_limit():
    r = run()
    ax, t_ipo, radius = r.machine.axes.y, r.machine.ipo_cycle_s, 5.0
    cap = math.sqrt(ax.transition_jerk_mm_s3 * t_ipo * radius)  # ΔK = 1/R on y
    assert cap < 80.0  # the cap binds below the programmed feed
    reason, axis, _, v_lim = r.plan.limit.why(20.0)
    assert reason is LimitReason.TRANSITION_JERK and axis == 1
    assert v_lim == pytest.approx(cap, rel=1e-9)
    t = np.linspace(0.0, r.plan.duration_s, 400_001)
    s, v, _, _ = r.plan.sample(t)
    assert v[np.abs(s - 20.0) < 1e-3].max() <= cap * (1 + 1e-6)
    assert r.metrics["limit_violations"] == 0
    # the finite-difference jerk of the set-points at the jump: above j_max (the step), within j_max + J
    traj = r.trajectory
    near = np.abs(traj.s_mm - 20.0) < 0.5
    jerk_y = np.abs(traj.jerk_mm_s3[near, 1]).max()
    assert ax.max_jerk_mm_s3 < jerk_y <= (ax.max_jerk_mm_s3 + ax.transition_jerk_mm_s3) * 1.005


def test_a_larger_transition_jerk_lets_the_jump_pass_faster():
    tight = run(*[f"axes.{a}.transition_jerk_mm_s3=100000" for a in "xyz"])
    loose = run(*[f"axes.{a}.transition_jerk_mm_s3=1e9" for a in "xyz"])
    assert tight.plan.limit.why(20.0)[3] == pytest.approx(math.sqrt(1e5 * tight.machine.ipo_cycle_s * 5.0))
    assert loose.plan.limit.why(20.0)[0] is not LimitReason.TRANSITION_JERK
    assert tight.metrics["cycle_time_s"] > loose.metrics["cycle_time_s"]
    assert tight.metrics["limit_violations"] == loose.metrics["limit_violations"] == 0


def test_an_axis_without_a_transition_jerk_gives_no_cap_from_that_axis():


    mach = load_machine("kx10")
    no_y = dataclasses.replace(mach, axes=dataclasses.replace(
        mach.axes, y=dataclasses.replace(mach.axes.y, transition_jerk_mm_s3=None)))
    r = simulate(read_program("t.mpf", text=PROGRAM, dialect="sinumerik"), no_y)
    assert r.plan.limit.why(20.0)[0] is not LimitReason.TRANSITION_JERK  # the step is on y only
    assert r.metrics["limit_violations"] == 0


def _knee_jerk_brute(v, dt, dk, t_ipo, n_phi=2001):
    """Largest |third difference|/T³ of the set-points of one axis whose velocity jumps by v·dt
    and acceleration by v²·dk at a knee, over the knee's place φ in its IPO cycle (sampled)."""
    worst = 0.0
    t = np.arange(8) * t_ipo
    for phi in np.linspace(1e-9, 1.0, n_phi):
        t_k = (3.0 - phi) * t_ipo  # between set-points 2 and 3, at φ = (t_3 - t_k)/T
        h = np.maximum(t - t_k, 0.0)
        p = v * dt * h + 0.5 * v * v * dk * h * h
        worst = max(worst, np.abs(np.diff(p, 3)).max() / t_ipo**3)
    return worst


@pytest.mark.parametrize("dt, dk", [(0.3, 0.0), (0.0, 0.2), (0.05, 0.2), (0.2, 0.02), (0.01, 1.0), (-0.1, 0.3)])
def test_knee_jerk_cap_is_the_speed_at_which_the_brute_force_jerk_reaches_the_limit(dt, dk):

    t_ipo, j = 0.002, 50_000.0
    v = float(knee_jerk_cap(np.array([abs(dt)]), np.array([abs(dk)]), np.array([j]), t_ipo)[0])
    # the signs of ΔT_i and ΔK_i do not matter (φ runs over the whole cycle): brute force with dt's sign
    assert _knee_jerk_brute(v, dt, dk, t_ipo) == pytest.approx(j, rel=1e-5)
    assert _knee_jerk_brute(1.01 * v, dt, dk, t_ipo) > j


def test_knee_jerk_cap_without_any_jump_is_infinite():

    assert np.isinf(knee_jerk_cap(np.zeros(1), np.zeros(1), np.ones(1), 0.002)).all()


def test_a_line_meeting_an_arc_at_a_corner_is_capped_by_both_jumps_in_soft():
    """A G64 SOFT knee where a line 3° off +y meets a half circle of R = 2 mm starting along +y:
    the knee's cap counts the centripetal step v²·|ΔK_i| (ΔK = (1/R, 0, 0)) as well as the
    velocity jump v·|ΔT_i|, and the set-point jerk near the knee stays within j_max + J_trans."""

    ang, radius = math.radians(3.0), 2.0
    xk, yk = 20.0 * math.sin(ang), 20.0 * math.cos(ang)
    text = f"SOFT\nG64\nG1 X{xk:.9f} Y{yk:.9f} F4800\nG2 X{xk + 2 * radius:.9f} Y{yk:.9f} I{radius} J0\nG1 Y-30\nM30"
    r = simulate(read_program("t.mpf", text=text, dialect="sinumerik"), "kx10")
    ax = (r.machine.axes.x, r.machine.axes.y, r.machine.axes.z)
    d_t = np.abs(np.array([0.0, 1.0, 0.0]) - np.array([math.sin(ang), math.cos(ang), 0.0]))
    d_k = np.array([1.0 / radius, 0.0, 0.0])
    j_trans = np.array([a.transition_jerk_mm_s3 for a in ax])
    expected = knee_jerk_cap(d_t, d_k, j_trans, r.machine.ipo_cycle_s).min()
    reason, _, _, v_lim = r.plan.limit.why(20.0)
    assert reason is LimitReason.KNEE_JERK
    assert v_lim == pytest.approx(expected, rel=1e-6)
    # the cap without the centripetal step would be higher: the step is what binds here
    assert knee_jerk_cap(d_t, np.zeros(3), j_trans, r.machine.ipo_cycle_s).min() > 1.2 * expected
    traj = r.trajectory
    near = np.abs(traj.s_mm - 20.0) < 0.5
    for i in range(2):
        assert np.abs(traj.jerk_mm_s3[near, i]).max() <= (ax[i].max_jerk_mm_s3 + ax[i].transition_jerk_mm_s3) * 1.005
    assert r.metrics["limit_violations"] == 0
