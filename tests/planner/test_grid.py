"""Planner grid refinement: samples where a cap dips or the curvature is not resolved."""

from pathlib import Path

import numpy as np
import pytest

from controller.ipo.setpoints import interpolate
from controller.planner import PathSamples, PlannerLimits, plan_feed
from tests.support.analytic_paths import AnalyticPath, Curvy, Helix, Line, setpoint_limit_ratios
from controller.planner.grid import MAX_TURN_RAD, refine_grid

DATA = Path(__file__).resolve().parents[1] / "data" / "planner"

LIM = PlannerLimits(v_max_mm_s=(500.0,) * 3, a_max_mm_s2=(3000.0,) * 3, j_max_mm_s3=(50000.0,) * 3,
                    max_path_jerk_mm_s3=40000.0, curv_effect_on_path_accel=0.7, lookahead_blocks=100,
                    chord_tolerance_mm=0.001, ipo_cycle_s=0.002, max_accel_ovl_factor=1.2)


def _derivatives(path, calls=None):
    def der(s):
        if calls is not None:
            calls.append(s.size)
        return path.evaluate(s)[1:]
    return der


def _samples_on(path, s, feed):
    pos, tan, curv, dcurv = path.evaluate(s)
    n = s.size
    return PathSamples(s_mm=s, tangent=tan, curvature=curv, dcurvature=dcurv, feed_mm_s=np.full(n, feed),
                       line=np.full(n, 10), block=np.zeros(n, dtype=np.int64), block_end_s_mm=[s[-1]],
                       position_mm=pos)


def test_refinement_finds_jerk_the_samples_alias():
    """κ(s) = 0.05 + 0.3·cos(2πs/0.5): on a 0.25 mm grid every sample sits on a crest, where
    dκ/ds = 0, so the samples miss |Q| = 3.8 1/mm² (and the axis jerk v³·Q) in between."""
    path = AnalyticPath([Curvy(start=(0, 0, 0), length=20.0, heading_rad=0.0, kappa0=0.05, amp=(0.3,),
                               omega=(2 * np.pi / 0.5,), phase=(np.pi / 2,))])
    coarse = np.linspace(0.0, 20.0, 81)
    fine = refine_grid(coarse, _derivatives(path), LIM, 80.0)
    assert np.all(np.isin(coarse, fine)) and np.all(np.diff(fine) > 0.0)
    assert fine.size > 2 * coarse.size
    ratios = []
    for s in (coarse, fine):
        plan = plan_feed(_samples_on(path, s, 80.0), LIM)
        ratios.append(setpoint_limit_ratios(interpolate(plan, path.position_at, LIM.ipo_cycle_s), LIM)["jerk"])
    assert ratios[0] > 5.0  # the coarse grid cannot see it
    assert ratios[1] <= 1.005


def test_lines_need_no_refinement_and_arcs_only_to_the_turn_bound():
    calls = []
    line = AnalyticPath([Line((0, 0, 0), (30.0, 10.0, 0.0))])
    s = np.linspace(0.0, line.length_mm, 121)
    assert np.array_equal(refine_grid(s, _derivatives(line, calls), LIM, 80.0), s)
    assert calls == [s.size]  # straight intervals are never bisected
    arc = AnalyticPath([Helix(center=(0, 0, 0), radius_mm=2.0, start_rad=0.0, sweep_rad=6.0, pitch_mm=0.5)])
    k = 1.0 / np.hypot(2.0, 0.5 / (2 * np.pi)) * (2.0 / np.hypot(2.0, 0.5 / (2 * np.pi)))  # helix curvature
    fine = int(np.ceil(arc.length_mm * k / MAX_TURN_RAD)) + 2  # steps that turn less than the bound
    s = np.linspace(0.0, arc.length_mm, fine)
    assert np.array_equal(refine_grid(s, _derivatives(arc), LIM, 80.0), s)
    # 50 samples turn 0.12 rad per step (> MAX_TURN_RAD = 0.089): every step is halved once, no more
    s = np.linspace(0.0, arc.length_mm, 50)
    assert np.diff(s)[0] * k > MAX_TURN_RAD > 0.5 * np.diff(s)[0] * k
    refined = refine_grid(s, _derivatives(arc), LIM, 80.0)
    np.testing.assert_allclose(refined, np.linspace(0.0, arc.length_mm, 99), atol=1e-12)


def test_unresolved_curvature_is_resolved_whatever_the_feed():
    """The axis check lowers v_lim below the smooth caps where speed and path acceleration add up,
    so a curvature feature between samples is resolved even where every smooth cap is above the
    feed; the dips of the caps add samples only where a cap binds (a higher feed, more samples)."""
    path = AnalyticPath([Curvy(start=(0, 0, 0), length=20.0, heading_rad=0.0, kappa0=0.0, amp=(0.002,),
                               omega=(2 * np.pi / 0.5,), phase=(np.pi / 2,))])
    s = np.linspace(0.0, 20.0, 81)
    slow = refine_grid(s, _derivatives(path), LIM, 20.0)
    assert slow.size > s.size
    assert refine_grid(s, _derivatives(path), LIM, 500.0).size >= slow.size


def test_refinement_is_bounded():
    path = AnalyticPath([Curvy(start=(0, 0, 0), length=5.0, heading_rad=0.0, kappa0=0.05, amp=(0.3,),
                               omega=(2 * np.pi / 0.5,), phase=(np.pi / 2,))])
    s = np.linspace(0.0, 5.0, 21)
    one = refine_grid(s, _derivatives(path), LIM, 80.0, max_rounds=1)
    assert one.size <= 2 * s.size - 1
    floor = refine_grid(s, _derivatives(path), LIM, 80.0, min_step_mm=0.1)
    assert np.min(np.diff(floor)) >= 0.1 - 1e-12


@pytest.mark.parametrize("name", ["testpiece_bspline_comp025.mpf", "testpiece_bspline_comp005.mpf"])
def test_compensated_bspline_keeps_axis_jerk_at_c07(name):
    """Compensated B-splines concentrate their curvature change within a few hundredths of a
    mm where short inserted legs follow long ones: on the 0.25 mm grid the axis jerk reached
    79-100 m/s³ (limit 50) at c = 0.7; on the refined grid every limit holds."""
    from controller.nc import read_program
    from controller.path import PathSettings, build_path
    from controller.planner import path_samples
    from controller.ipo.limits import check_limits
    from machine_models import load_machine

    machine = load_machine("kx10", ["controller.curv_effect_on_path_accel=0.7"])
    path = build_path(read_program(DATA / name).blocks, PathSettings.from_machine(machine))
    samples = path_samples(path, machine)
    limits = PlannerLimits.from_machine(machine)
    plan = plan_feed(samples, limits)
    traj = interpolate(plan, lambda s: path.evaluate(s, 0)[0], limits.ipo_cycle_s)
    axes = machine.axes.as_arrays()
    violations = check_limits(traj, axes["max_velocity_mm_s"], axes["max_accel_mm_s2"], axes["max_jerk_mm_s3"],
                              limits.max_accel_ovl_factor, samples.knee_s_mm, samples.jump_s_mm)
    assert violations == ()
