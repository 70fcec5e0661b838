"""The planner grid on straight blocks: nominal near the ends, geometrically sparse in the middle."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from controller.nc import read_program
from controller.path import PathSettings, build_path
from controller.planner import DEFAULT_STEP_MM, PlannerLimits, path_samples, plan_feed
from controller.planner.grid import MAX_STEP_MM, nominal_grid
from controller.planner.scurve import scurve_distance_mm
from machine_models import load_machine


def _samples(text: str, *overrides: str, **kw):
    machine = load_machine("kx10", ["axes.x.max_mm=1e9", *overrides])
    path = build_path(read_program("t.mpf", text=text, dialect="sinumerik").blocks, PathSettings.from_machine(machine))
    return path, machine, path_samples(path, machine, **kw)


def _zone_mm(machine, feed_mm_s: float) -> float:
    """Rest to ``feed_mm_s`` at the lowest axis limits (kx10: exact split, no path share)."""
    lim = PlannerLimits.from_machine(machine)
    assert lim.shares()[1] == lim.shares()[3] == 1.0
    return float(scurve_distance_mm(0.0, feed_mm_s, min(lim.a_max_mm_s2),
                                    min(min(lim.j_max_mm_s3), lim.max_path_jerk_mm_s3)))


def test_a_1km_line_costs_its_stopping_zones_not_its_length():
    """G1 X1000000 F6000: 4e6 nominal steps, but the planner needs the 5 mm stopping zone at
    each end (rest to 100 mm/s at 3 m/s², 40 m/s³) and ~log2(1 m / 0.25 mm) doublings to each
    side of the 1 m cap: O(100) samples."""
    length = 1.0e6
    _, machine, smp = _samples("G1 X1000000 F6000\nM30\n")
    zone = _zone_mm(machine, 100.0) + DEFAULT_STEP_MM
    doublings = int(np.ceil(np.log2(MAX_STEP_MM / DEFAULT_STEP_MM)))
    bound = 2 * (zone / DEFAULT_STEP_MM + 2 + doublings) + length / MAX_STEP_MM + 2
    assert smp.s_mm.size <= bound < 1200 < length / DEFAULT_STEP_MM / 1000
    assert smp.s_mm[0] == 0.0 and smp.s_mm[-1] == pytest.approx(length, rel=1e-15)
    gaps = np.diff(smp.s_mm)
    assert np.max(gaps) <= MAX_STEP_MM + 1e-9
    for near in (smp.s_mm <= zone, smp.s_mm >= length - zone):  # nominal within each stopping zone
        assert np.max(np.diff(smp.s_mm[near])) <= DEFAULT_STEP_MM + 1e-9
    assert np.all(gaps[1:] <= 2.0 * gaps[:-1] + 1e-9) and np.all(gaps[:-1] <= 2.0 * gaps[1:] + 1e-9)


def test_a_100km_line_is_planned_in_bounded_memory():
    """Issue 16: G1 X100000000 F1000 asked for 4e8 samples; now ~L/MAX_STEP_MM."""
    _, machine, smp = _samples("G1 X100000000 F1000\nM30\n")
    assert smp.s_mm.size <= 1.0e8 / MAX_STEP_MM + 200
    plan = plan_feed(smp, PlannerLimits.from_machine(machine))
    # rest to 16.67 mm/s and back is a few tenths of a second; the rest is cruise at the feed
    assert plan.duration_s == pytest.approx(1.0e8 / (1000.0 / 60.0), rel=1e-6)


PROGRAM = """G1 X10 Y10 F600
X120 F3000
G2 X140 Y30 CR=20
G1 Y400 F12000
X-200 Y420
G0 X-200 Y0 Z50
G1 Z0 F1200
X0 Y0
M30
"""


@pytest.mark.parametrize("max_step_mm", [4.0, 40.0, MAX_STEP_MM])
def test_line_grid_does_not_decide_the_plan(max_step_mm):
    """The sparse middle of the lines changes neither the plan's time nor its speed at the
    samples both grids hold: the same as on the uniform 0.25 mm grid (max_step = step)."""
    _, machine, dense = _samples(PROGRAM, max_step_mm=DEFAULT_STEP_MM)
    _, _, sparse = _samples(PROGRAM, max_step_mm=max_step_mm)
    assert sparse.s_mm.size < dense.s_mm.size
    assert np.all(np.isin(sparse.s_mm, dense.s_mm))  # a subset of the uniform grid
    limits = PlannerLimits.from_machine(machine)
    p_dense, p_sparse = plan_feed(dense, limits), plan_feed(sparse, limits)
    assert p_sparse.duration_s == pytest.approx(p_dense.duration_s, rel=1e-9, abs=1e-9)
    common, a, b = np.intersect1d(dense.s_mm, sparse.s_mm, return_indices=True)
    np.testing.assert_allclose(p_sparse.limit.v_mm_s[b], p_dense.limit.v_mm_s[a], rtol=1e-12)


@settings(max_examples=200, deadline=None)
@given(length=st.floats(0.01, 1.0e6), zone=st.floats(0.0, 500.0), step=st.sampled_from([0.05, 0.25, 1.0]),
       cap=st.floats(0.1, 5000.0))
def test_nominal_grid_on_one_straight_block(length, zone, step, cap):
    """Invariants: a subset of the uniform grid holding both ends; uniform within the zones;
    no gap above the cap (or the step); each gap at most twice its neighbour."""
    cap = max(cap, length / 1e4)  # (at most ~10^4 cruise samples per example)
    s = nominal_grid(np.array([0.0]), np.array([length]), step, np.array([True]), np.array([zone]), cap)
    n = max(1, int(np.ceil(length / step - 1e-9)))
    h = length / n
    k = np.rint(s / h)
    np.testing.assert_allclose(s[:-1], k[:-1] * h, rtol=0, atol=1e-9 * max(length, 1.0))
    assert s[0] == 0.0 and s[-1] == length
    gaps = np.diff(s)
    assert np.max(gaps) <= max(cap, h) + 1e-12 * length
    near = (s <= zone) | (s >= length - zone)
    idx = k.astype(np.int64)
    for side in (near & (s <= 0.5 * length), near & (s > 0.5 * length)):
        if np.count_nonzero(side) > 1:
            assert np.all(np.diff(idx[side]) == 1)
    tol = 1e-12 * length
    assert np.all(gaps[1:] <= 2.0 * gaps[:-1] + tol) and np.all(gaps[:-1] <= 2.0 * gaps[1:] + tol)


def test_curved_blocks_keep_the_uniform_grid():
    text = "G1 X0 Y0 F3000\nG2 X0 Y0 I500 J0\nM30\n"
    _, _, smp = _samples(text)
    _, _, uniform = _samples(text, max_step_mm=DEFAULT_STEP_MM)
    np.testing.assert_array_equal(smp.s_mm, uniform.s_mm)
    assert np.max(np.diff(smp.s_mm)) <= DEFAULT_STEP_MM + 1e-12


def test_md20602_widens_the_stopping_zone_by_the_path_share():
    """With accel_split = md20602 the curved samples' path budget is (1 - c)·a_i: a look-ahead
    buffer holding them brakes over a longer distance, so the nominal zone grows with it."""
    text = "G1 X100000 F6000\nM30\n"
    _, plain, exact = _samples(text)
    _, machine, md = _samples(text, "controller.accel_split=md20602", "controller.curv_effect_on_path_accel=0.7")
    lim = PlannerLimits.from_machine(machine)
    _, a_share, _, j_share = lim.shares()
    zone = float(scurve_distance_mm(0.0, 100.0, min(lim.a_max_mm_s2) * a_share,
                                    min(min(lim.j_max_mm_s3) * j_share, lim.max_path_jerk_mm_s3)))
    assert a_share == pytest.approx(0.3) and zone > _zone_mm(plain, 100.0)
    near = md.s_mm >= 100000.0 - zone
    assert np.max(np.diff(md.s_mm[near])) <= DEFAULT_STEP_MM + 1e-9
    assert md.s_mm.size > exact.s_mm.size
