"""Planner parts: input types, velocity-limit reasons, passes, FeedPlan sampling, interpolator,
toppra reference (controller/planner/*, controller/ipo/setpoints.py)."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import ruckig

from controller.errors import MachineConfigError, PlanningError
from controller.ipo.setpoints import hermite_position, interpolate
from controller.planner import LimitReason, PlannerLimits, Profile, plan_feed, velocity_limit
from tests.support.analytic_paths import AnalyticPath, Helix, Line
from controller.planner.reference import reference_time
from controller.planner.scurve import scurve_distance_mm
from controller.planner.soft import initial_critical_points, s_curve_passes
from controller.nc import read_program
from controller.planner import reference as ref_mod
from controller.simulate import simulate

LIM = PlannerLimits(v_max_mm_s=(1000.0,) * 3, a_max_mm_s2=(3000.0,) * 3, j_max_mm_s3=(50000.0,) * 3,
                    max_path_jerk_mm_s3=1e9, lookahead_blocks=1000, chord_tolerance_mm=0.01)


def line_samples(feed=100.0, end=(10.0, 0.0, 0.0), **kw):
    path = AnalyticPath([Line((0, 0, 0), end)])
    return path, path.samples(feed, **kw)


# --- input types -----------------------------------------------------------------------

def test_samples_are_read_only_and_validated():
    _, smp = line_samples()
    with pytest.raises(ValueError):
        smp.s_mm[3] = 1.0
    bad = np.array(smp.s_mm)
    bad[5] = bad[4]
    with pytest.raises(ValueError, match="strictly increasing"):
        replace(smp, s_mm=bad)
    with pytest.raises(ValueError, match="not on the sample grid"):
        replace(smp, stop_s_mm=np.array([0.123456]))
    with pytest.raises(ValueError, match="shape"):
        replace(smp, tangent=smp.tangent[:, :2])


def test_limits_validation_and_from_machine():
    with pytest.raises(MachineConfigError, match="curv_effect_on_path_accel"):
        replace(LIM, curv_effect_on_path_accel=1.0)
    with pytest.raises(MachineConfigError, match="a_max_mm_s2"):
        replace(LIM, a_max_mm_s2=(1.0, -2.0, 3.0))
    axis = SimpleNamespace(max_velocity_mm_s=500.0, max_accel_mm_s2=2000.0, max_jerk_mm_s3=40000.0)
    ctl = SimpleNamespace(ipo_cycle_s=0.002, lookahead_blocks=64, max_path_jerk_mm_s3=40000.0,
                          curv_effect_on_path_accel=0.3, max_accel_ovl_factor=1.2,
                          chord_tolerance_mm=0.002)
    machine = SimpleNamespace(axes=SimpleNamespace(x=axis, y=axis, z=axis), controller=ctl)
    lim = PlannerLimits.from_machine(machine)
    assert lim.a_max_mm_s2 == (2000.0,) * 3 and lim.lookahead_blocks == 64 and lim.accel_split == "exact"
    assert lim.shares() == (1.0, 1.0, 1.0, 1.0) and lim.exemption_rules == ()
    ctl.accel_split, ctl.curv_effect_on_path_jerk = "md20602", 0.0
    lim = PlannerLimits.from_machine(machine)
    assert lim.shares() == pytest.approx((0.3, 0.7, 1.0, 1.0))
    assert lim.exemption_rules == ("md20603_no_reservation",)


def test_from_machine_reads_the_shipped_machine():
    machine_models = pytest.importorskip("machine_models")
    lim = PlannerLimits.from_machine(machine_models.load_machine("kx10"))
    assert lim.ipo_cycle_s > 0 and len(lim.j_max_mm_s3) == 3


# --- velocity limit ----------------------------------------------------------------------

def test_reasons_feed_axis_velocity_and_stop():
    _, smp = line_samples(feed=100.0, end=(10.0, 10.0, 0.0))
    vl = velocity_limit(smp, replace(LIM, v_max_mm_s=(50.0, 1000.0, 1000.0)))
    assert vl.reason[0] == LimitReason.STOP and vl.v_mm_s[-1] == 0.0
    mid = smp.s_mm.size // 2
    assert vl.reason[mid] == LimitReason.AXIS_VELOCITY and vl.axis[mid] == 0
    assert vl.v_mm_s[mid] == pytest.approx(50.0 * np.sqrt(2.0))
    vl = velocity_limit(smp, LIM)
    assert vl.reason[mid] == LimitReason.FEED and vl.why(smp.s_mm[mid])[0] == LimitReason.FEED


def test_reasons_on_a_circle():
    path = AnalyticPath([Helix((0, 0, 0), 5.0, -np.pi / 2, 2 * np.pi)])
    smp = path.samples(1000.0, ds_mm=0.05)
    k = np.argmin(np.abs(smp.s_mm - 5.0 * np.pi / 2))  # θ = 0: K along -X
    lim = replace(LIM, j_max_mm_s3=(1e7,) * 3)
    vl = velocity_limit(smp, lim)
    assert vl.reason[k] == LimitReason.CENTRIPETAL_ACCEL and vl.axis[k] == 0
    assert vl.v_mm_s[k] == pytest.approx(np.sqrt(3000.0 * 5.0), rel=1e-3)
    vl = velocity_limit(smp, replace(lim, chord_tolerance_mm=1e-5))
    assert vl.reason[k] == LimitReason.CHORD_ERROR
    assert vl.v_mm_s[k] == pytest.approx(np.sqrt(8e-5 * 5.0) / LIM.ipo_cycle_s, rel=1e-3)
    vl = velocity_limit(smp, LIM)  # v³·|Q_y| = v³/R² reaches 50 m/s³ below √(a·R)
    assert vl.reason[k] == LimitReason.CENTRIPETAL_JERK
    assert vl.v_mm_s[k] == pytest.approx(np.cbrt(50000.0 * 25.0), rel=1e-4)  # exact: the constant-speed cap
    assert velocity_limit(smp, LIM, Profile.BRISK).reason[k] == LimitReason.CENTRIPETAL_ACCEL  # no jerk limit


def test_boundary_sample_takes_the_lower_feed_and_lookahead_reason():
    path = AnalyticPath([Line((0, 0, 0), (5, 0, 0)), Line((5, 0, 0), (10, 0, 0))])
    smp = path.samples(np.array([200.0, 50.0]), ds_mm=0.1)
    vl = velocity_limit(smp, LIM)
    k = np.argmin(np.abs(smp.s_mm - 5.0))
    assert vl.v_mm_s[k] == 50.0 and vl.reason[k] == LimitReason.FEED
    _, smp = line_samples(feed=500.0, end=(20.0, 0, 0), ds_mm=0.05, block_mm=0.1)
    vl = velocity_limit(smp, replace(LIM, lookahead_blocks=4))
    assert np.sum(vl.reason == LimitReason.LOOKAHEAD) > 0.9 * smp.s_mm.size
    assert np.all(np.isfinite(velocity_limit(smp, LIM, lookahead=False).v_mm_s))


def test_zero_feed_names_the_line():
    _, smp = line_samples()
    feed = np.array(smp.feed_mm_s)
    feed[7] = 0.0
    with pytest.raises(PlanningError, match=f"NC line {smp.line[7]}"):
        plan_feed(replace(smp, feed_mm_s=feed), LIM)


def test_stops_are_zero_and_planned_to_rest():
    _, smp = line_samples(feed=200.0, end=(10.0, 0, 0), ds_mm=0.05)
    smp = replace(smp, stop_s_mm=np.array([3.0, 3.05]))  # adjacent stops: a rest-to-rest hop
    for profile in (Profile.SOFT, Profile.BRISK):
        plan = plan_feed(smp, LIM, profile)
        for s_stop in (3.0, 3.05):  # a piece starts there, at rest
            k = np.argmin(np.abs(plan.s0_mm - s_stop))
            assert plan.s0_mm[k] == pytest.approx(s_stop, abs=1e-9) and abs(plan.v0_mm_s[k]) < 1e-9


# --- SOFT internals ----------------------------------------------------------------------

def test_critical_points_plateaus_and_ends():
    v = np.array([0, 5, 3, 3, 3, 6, 6, 2, 4, 0], dtype=float)
    np.testing.assert_array_equal(initial_critical_points(v), [0, 2, 4, 7, 9])


def test_passes_make_every_piece_reachable():
    rng = np.random.default_rng(3)
    cap = rng.uniform(0.0, 200.0, 300)
    cap[[0, -1]] = 0.0
    d = rng.uniform(0.01, 3.0, 299)
    v = s_curve_passes(cap, d, np.full(299, 3000.0), np.full(299, 50000.0))
    assert np.all(v <= cap)
    need = scurve_distance_mm(v[:-1], v[1:], 3000.0, 50000.0)
    assert np.all(need <= d * (1 + 1e-9))


def test_plan_is_continuous_and_matches_ruckig_at_time():
    _, smp = line_samples(feed=300.0, end=(50.0, 0, 0))
    plan = plan_feed(smp, LIM)
    end = plan.t0_s + plan.piece_duration_s
    s_end, v_end, a_end, _ = plan.sample(end[:-1] - 1e-12)
    np.testing.assert_allclose(s_end, plan.s0_mm[1:], atol=1e-9)
    np.testing.assert_allclose(v_end, plan.v0_mm_s[1:], atol=1e-6)
    np.testing.assert_allclose(a_end, plan.a0_mm_s2[1:], atol=1e-3)
    otg, inp, traj = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [50.0], [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [300.0], [3000.0], [50000.0]
    otg.calculate(inp, traj)
    assert traj.duration == pytest.approx(plan.duration_s, rel=1e-9)
    for t in np.linspace(0, traj.duration, 37):
        p, v, a = traj.at_time(t)
        s_, v_, a_, _ = plan.sample(np.array([t]))
        assert s_[0] == pytest.approx(p[0], abs=1e-9) and v_[0] == pytest.approx(v[0], abs=1e-7)


# --- interpolator ------------------------------------------------------------------------

def test_interpolator_setpoints_lines_and_read_only():
    path = AnalyticPath([Line((0, 0, 0), (5, 0, 0)), Line((5, 0, 0), (5, 5, 0))])
    smp = path.samples(100.0, ds_mm=0.05)
    plan = plan_feed(smp, LIM)
    traj = interpolate(plan, path.position_at, 0.001)
    assert traj.t_s[-1] >= plan.duration_s > traj.t_s[-2]
    assert np.all(np.diff(traj.t_s) == pytest.approx(0.001))
    np.testing.assert_allclose(traj.pos_mm[-1], [5, 5, 0], atol=1e-12)
    assert set(np.unique(traj.line)) == {10, 20}
    assert traj.line[0] == 10 and traj.line[-1] == 20
    with pytest.raises(ValueError):
        traj.pos_mm[0, 0] = 1.0


def test_hermite_positions_from_samples():
    path = AnalyticPath([Helix((0, 0, 0), 10.0, 0.0, np.pi, pitch_mm=3.0)])
    smp = path.samples(100.0, ds_mm=0.2)
    s = np.linspace(0, smp.length_mm, 3001)
    err = np.abs(hermite_position(smp)(s) - path.position_at(s))
    assert np.max(err) < 1e-8
    traj = interpolate(plan_feed(smp, LIM), smp, 0.001)
    assert np.max(np.abs(traj.pos_mm - path.position_at(traj.s_mm))) < 1e-8


# --- toppra reference ----------------------------------------------------------------------

def test_reference_on_a_line_is_the_trapezoid():
    _, smp = line_samples(feed=300.0, end=(100.0, 0, 0), ds_mm=0.05)
    ref = reference_time(smp, LIM)
    assert ref.reference_time_s == pytest.approx(100.0 / 300.0 + 300.0 / 3000.0, rel=2e-3)
    assert ref.reference_time_s <= plan_feed(smp, LIM, Profile.BRISK).duration_s * (1 + 1e-6)
    assert ref.v_mm_s[0] == 0.0 and np.max(ref.v_mm_s) == pytest.approx(300.0, rel=1e-6)


def test_closed_form_step_matches_ruckig():
    from controller.planner.pieces import PieceTable, Ruckig1D, solve_step

    rng = np.random.default_rng(5)
    n = 300
    v0, v1 = rng.uniform(0.0, 200.0, n), rng.uniform(0.0, 200.0, n)
    a, j = rng.uniform(300.0, 5000.0, n), rng.uniform(5e3, 5e5, n)
    d = scurve_distance_mm(v0, v1, a, j) * rng.uniform(1.0, 3.0, n) + 1e-6
    rows = np.arange(n)
    closed, ref = PieceTable(n), PieceTable(n)
    solve_step(closed, rows, d, v0, v1, a, j)
    Ruckig1D().solve(ref, rows, d, v0, v1, np.maximum(v0, v1), a, a, j)
    np.testing.assert_allclose(closed.t.sum(axis=1), ref.t.sum(axis=1), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(closed.p[:, 7], d, rtol=1e-9)
    np.testing.assert_allclose(closed.v[:, 7], v1, atol=1e-6)


def test_a_toppra_failure_leaves_no_reference_time_and_warns_instead_of_refusing_the_run(monkeypatch):
    """toppra failing on a section is the reference's problem, not the program's: the run goes on,
    the metrics carry no reference time, a ReferenceWarning names the section's NC line."""

    prog = read_program("t.mpf", text="G1 X20 F3000\nG9 X40 Y5\nG1 X60\nM30", dialect="sinumerik")
    ok = simulate(prog, "kx10", reference=True)
    assert ok.metrics["reference_time_s"] > 0.0
    calls = []

    def fail_second(*args):
        calls.append(1)
        return None if len(calls) == 2 else real(*args)

    real = ref_mod._solve_section
    monkeypatch.setattr(ref_mod, "_solve_section", fail_second)
    with pytest.warns(ref_mod.ReferenceWarning, match="NC line"):
        r = simulate(prog, "kx10", reference=True)
    assert r.reference.reference_time_s is None and r.reference.failure
    assert np.isnan(r.reference.v_mm_s).any() and not np.isnan(r.reference.v_mm_s).all()
    assert r.metrics["reference_time_s"] is None and r.metrics["cycle_time_over_reference"] is None
    assert r.metrics["reference_failure"] == r.reference.failure
    assert "reference_time_s" not in simulate(prog, "kx10").metrics  # not asked for: no key at all
    assert r.metrics["cycle_time_s"] == ok.metrics["cycle_time_s"]
