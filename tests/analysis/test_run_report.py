"""The run report: the CAM polyline of a program, the plan's slowest zones, the report's dict."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from controller.analysis.run_report import (
    MAX_REFERENCE_SAMPLES, REFERENCE_STEP_MM, PlannedSlowZone, binding_sample, cam_points, plan_time_at,
    reference_step_mm, slowest_zones,
)
from controller.nc import read_program
from controller.path import PathSettings, build_path
from controller.planner import PlannerLimits, path_samples, plan_feed
from machine_models import load_machine

PROGRAM = "G1 X10 F3000\nG4 F1\nY10\nX10\nG2 X20 Y10 CR=5\nG1 G9 X30\nX40\nM30\n"


def _program_and_path(text: str = PROGRAM):
    machine = load_machine("kx10")
    prog = read_program("t.mpf", text=text, dialect="sinumerik")
    return machine, prog, build_path(prog.blocks, PathSettings.from_machine(machine))


def test_reference_step_is_fine_on_short_paths_and_bounded_in_count_on_long_ones():
    assert reference_step_mm(100.0) == REFERENCE_STEP_MM
    assert reference_step_mm(1e6) == pytest.approx(1e6 / MAX_REFERENCE_SAMPLES)


def test_cam_points_are_the_programmed_points_and_the_arc_itself():
    _, prog, path = _program_and_path()
    pts, lines = cam_points(prog, path)
    # start, the line ends (the dwell and the zero-length X10 add no point), then the arc
    np.testing.assert_allclose(pts[:3], [[0, 0, 0], [10, 0, 0], [10, 10, 0]], atol=1e-12)
    np.testing.assert_array_equal(lines[:3], [1, 1, 3])
    arc = lines == 5
    n_arc = math.ceil(5 * math.pi / REFERENCE_STEP_MM)  # points every step along the half circle
    assert np.count_nonzero(arc) == n_arc
    np.testing.assert_allclose(np.linalg.norm(pts[arc] - [15.0, 10.0, 0.0], axis=1), 5.0, atol=1e-9)
    np.testing.assert_allclose(pts[arc][-1], [20, 10, 0], atol=1e-9)
    np.testing.assert_allclose(pts[-2:], [[30, 10, 0], [40, 10, 0]], atol=1e-12)
    assert np.all(np.any(np.diff(pts, axis=0) != 0, axis=1))  # no repeated point


def _plan(text: str, *overrides: str):
    machine = load_machine("kx10", list(overrides))
    prog = read_program("t.mpf", text=text, dialect="sinumerik")
    path = build_path(prog.blocks, PathSettings.from_machine(machine))
    samples = path_samples(path, machine)
    return samples, plan_feed(samples, PlannerLimits.from_machine(machine))


def test_plan_time_at_inverts_the_plan():
    samples, plan = _plan(PROGRAM)
    s = samples.s_mm
    t, v = plan_time_at(plan, s)
    assert np.all(np.diff(t) > 0) and t[0] == 0.0 and t[-1] == pytest.approx(plan.duration_s, abs=1e-9)
    s_back, v_back, _, _ = plan.sample(t)  # the forward evaluation at those times
    np.testing.assert_allclose(s_back, s, rtol=0, atol=1e-9)
    np.testing.assert_allclose(v, v_back, rtol=0, atol=1e-6)
    # and against a fine sampling of the plan in time
    tt = np.linspace(0.0, plan.duration_s, 400_001)
    ss, vv, _, _ = plan.sample(tt)
    np.testing.assert_allclose(v, np.interp(s, ss, vv), rtol=0, atol=2e-3 * vv.max())


def test_binding_sample_is_the_bottom_braked_for_or_come_from():
    v = np.array([0.0, 2.0, 4.0, 3.0, 1.0, 2.0, 2.0, 5.0, 0.0])
    # 0 bottom; 1 rises from 0; 2 (a peak) falls towards 4; 3 falls; 4 bottom; 5 rose from 4;
    # 6 flat, then rises: a bottom (it rides its own limit); 7 falls towards 8; 8 bottom (the end)
    np.testing.assert_array_equal(binding_sample(v), [0, 0, 4, 4, 4, 4, 6, 8, 8])


def test_slowest_zones_name_the_binding_limit_and_the_lines_most_time_lost_first():
    samples, plan = _plan(PROGRAM)
    zones = slowest_zones(plan, samples)
    assert 1 <= len(zones) <= 5 and all(isinstance(z, PlannedSlowZone) for z in zones)
    assert [z.lost_s for z in zones] == sorted((z.lost_s for z in zones), reverse=True)
    stop = next(z for z in zones if z.s_start_mm <= 10.0 <= z.s_end_mm)  # the dwell's stop at X10
    assert stop.binding_limit == "stop" and stop.lines[0] <= 1 and stop.min_feed_ratio < 1e-3
    for z in zones:
        assert z.min_feed_ratio < 0.9 and z.s_start_mm <= z.s_end_mm and z.lines[0] <= z.lines[1]
        assert 0.0 < z.lost_s < z.duration_s
    d = zones[0].to_dict()
    assert list(d) == ["s_start_mm", "s_end_mm", "min_feed_ratio", "binding_limit", "axis", "lines", "duration_s",
                       "lost_s"]
    assert json.loads(json.dumps(d)) == d


def _time_between(plan, s_a: float, s_b: float) -> float:
    """Time the plan spends in [s_a, s_b], from a fine sampling in time (independent of the
    inversion)."""
    t = np.linspace(0.0, plan.duration_s, 2_000_001)
    s, _, _, _ = plan.sample(t)
    return float(np.interp(s_b, s, t, left=0.0) - np.interp(s_a, s, t))


def test_a_zone_lost_time_is_its_time_minus_the_time_at_the_programmed_feed():
    samples, plan = _plan("G1 X20 F3000\nY20\nX0\nY0\nM30\n")  # a square: three knees, two stops
    zones = slowest_zones(plan, samples)
    # SOFT: each knee is held by its jerk cap (MD32432), the ends by the stops
    assert sorted(z.binding_limit for z in zones) == ["knee_jerk"] * 3 + ["stop"] * 2
    s = samples.s_mm
    for z in zones:
        # the samples' weights reach half an interval beyond the zone's end samples (the grid is
        # not uniform: sparse in the middle of the lines)
        a, b = np.searchsorted(s, [z.s_start_mm, z.s_end_mm])
        lo = 0.5 * (s[max(a - 1, 0)] + s[a])
        hi = 0.5 * (s[b] + s[min(b + 1, s.size - 1)])
        inside = _time_between(plan, lo, hi)
        nominal = (hi - lo) / 50.0
        assert z.duration_s == pytest.approx(inside, rel=0.02)
        assert z.lost_s == pytest.approx(inside - nominal, rel=0.03)


SHORT_BLOCKS = "G1 F6000\n" + "".join(f"X{0.05 * i:.2f}\n" for i in range(1, 401)) + "M30\n"


def test_a_look_ahead_limited_run_is_labelled_lookahead_and_stops_only_at_its_ends():
    """400 collinear blocks of 0.05 mm with a 5-block buffer: the speed never reaches 0.9·F,
    so one slow stretch covers the whole program; the look-ahead holds it, the ends stop."""
    samples, plan = _plan(SHORT_BLOCKS, "controller.lookahead_blocks=5")
    zones = slowest_zones(plan, samples)
    assert zones[0].binding_limit == "lookahead" and zones[0].s_start_mm < 1.0 and zones[0].s_end_mm > 19.0
    assert zones[0].lost_s > 0.9 * sum(z.lost_s for z in zones)
    for z in zones:
        assert z.binding_limit in ("lookahead", "stop")
        if z.binding_limit == "stop":  # only the start and the end stop
            assert z.s_start_mm == 0.0 or z.s_end_mm == pytest.approx(samples.length_mm)
    # with a buffer that lets it reach the feed, nothing is held by the look-ahead
    samples, plan = _plan(SHORT_BLOCKS)
    assert "lookahead" not in {z.binding_limit for z in slowest_zones(plan, samples)}
