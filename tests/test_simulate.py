"""The controller loop end to end: analytic cases and invariants (``vcnc simulate``: tests/cli/test_simulate.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from controller.ipo.setpoints import concatenate
from controller.nc import read_program
from controller.simulate import simulate

KX10_LINE = ("controller.max_path_jerk_mm_s3=40000", "controller.curv_effect_on_path_accel=0")


def run(text: str, *overrides: str, **kw):
    prog = read_program("t.mpf", text=text, dialect="sinumerik")
    return simulate(prog, "kx10", overrides=overrides, **kw)


def test_straight_line_rest_to_rest_matches_the_jerk_limited_closed_forms():
    # reaches v and a_max: T = L/v + v/a + a/j
    r = run("G1 X300 F18000\nM30", *KX10_LINE)
    a, j = r.machine.axes.x.max_accel_mm_s2, min(40000.0, r.machine.axes.x.max_jerk_mm_s3)
    v = 300.0
    assert v > a * a / j
    assert r.metrics["cycle_time_s"] == pytest.approx(300 / v + v / a + a / j, rel=0.005, abs=r.machine.ipo_cycle_s)
    # reaches v but not a_max (v < a²/j): the acceleration is a triangle, T = L/v + 2·sqrt(v/j)
    r = run("G1 X100 F6000\nM30", *KX10_LINE)
    v = 100.0
    assert v < a * a / j
    assert r.metrics["cycle_time_s"] == pytest.approx(100 / v + 2 * math.sqrt(v / j), rel=0.005,
                                                      abs=r.machine.ipo_cycle_s)
    assert r.metrics["limit_violations"] == 0


def test_ends_at_rest_at_the_last_point_and_s_never_decreases():
    r = run("G0 X0 Y0 Z5\nG1 Z0 F3000\nX20 Y10\nG2 X40 Y10 CR=10\nG1 X60 Y0\nM30")
    traj = r.trajectory
    assert np.all(np.diff(traj.s_mm) >= -1e-12)
    np.testing.assert_allclose(traj.pos_mm[-1], [60, 0, 0], atol=1e-9)
    assert traj.feed_mm_s[-1] == 0.0
    assert r.metrics["cycle_time_s"] >= r.metrics["nominal_time_s"] * (1 - 1e-9)


def test_dwell_adds_its_time_and_holds_the_position():
    plain = run("G1 G9 X10 F600\nX20\nM30")  # the same exact stop, without the dwell
    dwell = run("G1 X10 F600\nG4 F1.5\nX20\nM30")
    assert dwell.metrics["cycle_time_s"] - plain.metrics["cycle_time_s"] == pytest.approx(1.5, abs=0.005)
    held = dwell.trajectory.pos_mm[np.abs(dwell.trajectory.pos_mm[:, 0] - 10) < 1e-9]
    assert len(held) * dwell.machine.ipo_cycle_s >= 1.5


def test_exact_stop_brings_the_feed_to_zero():
    r = run("G1 X10 F3000\nG9 X20\nX30\nM30")
    t = np.linspace(0.0, r.plan.duration_s, 200_001)
    s, v, _, _ = r.plan.sample(t)
    assert v[np.abs(s - 20.0) < 1e-3].min() < 1e-6
    assert v[np.abs(s - 10.0) < 1e-3].min() > 10.0  # no stop at the G64 joint


def test_metrics_keys():
    r = run("G1 X10 Y5 F3000\nM30", reference=False)
    for key in ("cycle_time_s", "nominal_time_s", "path_length_mm", "slowdown", "max_contour_error_mm",
                "rms_contour_error_mm", "p95_contour_error_mm", "max_contour_error_first_order_mm",
                "rms_contour_error_first_order_mm", "max_following_error_mm", "limit_violations"):
        assert key in r.metrics and math.isfinite(r.metrics[key])
    for gone in ("max_exact_contour_error_mm", "rms_exact_contour_error_mm", "p95_exact_contour_error_mm",
                 "contour_error_method", "reference_time_s"):
        assert gone not in r.metrics
    assert r.metrics["path_length_mm"] == pytest.approx(math.hypot(10, 5))
    assert r.metrics == r.report.to_dict() and json.loads(json.dumps(r.to_dict()))["blocks"] == 2


CONTOUR = "G1 X10 Y5 F3000\nG2 X20 Y5 CR=5\nG1 X30 Y0\nM30"


def test_contour_error_is_the_exact_distance_and_the_first_order_one_is_over_every_cycle():
    r = run(CONTOUR)
    m, contour = r.metrics, r.report.measures.contour
    assert m["exact_measure_stride"] == 1 and contour.error_mm.size == r.trajectory.t_s.size
    assert m["max_contour_error_mm"] == contour.error_mm.max()
    assert m["rms_contour_error_mm"] == pytest.approx(np.sqrt(np.mean(contour.error_mm**2)), rel=1e-12)
    first = r.report.contour_first_order_mm
    assert first.size == r.trajectory.t_s.size
    assert m["max_contour_error_first_order_mm"] == first.max()
    assert m["rms_contour_error_first_order_mm"] == pytest.approx(np.sqrt(np.mean(first**2)), rel=1e-12)
    # the two measures agree to first order in error / radius (R = 5 mm, errors of a few µm)
    assert m["max_contour_error_first_order_mm"] == pytest.approx(m["max_contour_error_mm"], rel=0.05)


def test_long_runs_measure_the_exact_distance_on_every_kth_cycle(monkeypatch):
    import controller.analysis.run_report as run_report

    full = run(CONTOUR)
    n = full.trajectory.t_s.size
    monkeypatch.setattr(run_report, "MAX_EXACT_SAMPLES", n // 3)
    part = run(CONTOUR)
    k = part.metrics["exact_measure_stride"]
    assert k == math.ceil((n - 1) / (n // 3)) and k > 1
    rows = np.arange(0, n, k) if (n - 1) % k == 0 else np.append(np.arange(0, n, k), n - 1)
    exact = full.report.measures.contour.error_mm[rows]
    assert part.metrics["max_contour_error_mm"] == exact.max()
    assert part.metrics["rms_contour_error_mm"] == pytest.approx(np.sqrt(np.mean(exact**2)), rel=1e-12)
    for key in ("max_contour_error_first_order_mm", "rms_contour_error_first_order_mm", "cycle_time_s",
                "max_following_error_mm", "ipo_cycles"):
        assert part.metrics[key] == full.metrics[key], key


def test_reference_time_includes_the_dwells():
    r = run("G1 X10 F600\nG4 F0.5\nX20\nM30", reference=True)
    assert r.metrics["reference_time_s"] == pytest.approx(r.reference.reference_time_s + 0.5, rel=1e-12)
    assert r.metrics["cycle_time_over_reference"] == pytest.approx(r.metrics["cycle_time_s"]
                                                                   / r.metrics["reference_time_s"])
    assert 1.0 <= r.metrics["cycle_time_over_reference"] < 1.5


def test_simulate_hands_every_cycle_to_on_chunk():
    rows, actual = [], []
    r = run("G1 X20 Y10 F3000\nG2 X40 Y10 CR=10\nG4 F0.05\nG1 X60 Y0\nM30",
            on_chunk=lambda t, a: (rows.append(t), actual.append(a)))
    assert r.stride == 1 and sum(t.t_s.size for t in rows) == r.metrics["ipo_cycles"] == r.trajectory.t_s.size
    np.testing.assert_array_equal(concatenate(rows).pos_mm, r.trajectory.pos_mm)
    np.testing.assert_array_equal(np.concatenate(actual), r.response.actual_mm)
    assert r.metrics["dwell_time_s"] == pytest.approx(0.05)


def test_feedforward_off_lags_by_v_over_kv():
    r = run("FFWOF\nG1 X200 F6000\nM30")
    kv = r.machine.drives.x.kv_1_s
    steady = np.abs(r.trajectory.feed_mm_s - 100.0) < 1e-9
    assert steady.sum() > 50
    lag = r.response.following_error_mm[steady, 0]
    assert lag[-1] == pytest.approx(100.0 / kv, rel=0.01)


SQUARE = "G1 X20 F3000\nY20\nX0\nY0\nM30"  # G64 SOFT (the defaults): three knees of 90°
CORNERS = np.array([[20.0, 0.0, 0.0], [20.0, 20.0, 0.0], [0.0, 20.0, 0.0]])


def fd_over(traj, order: int, limit: float) -> np.ndarray:
    """Cycles (C,) where some axis' backward difference of ``order`` exceeds 1.005·limit (at rest
    before t = 0; written out here, independently of the limit checks)."""
    x = np.vstack([np.repeat(traj.pos_mm[:1], 3, axis=0), traj.pos_mm])
    d = np.diff(x, n=order, axis=0)[-len(traj.pos_mm):] / traj.cycle_s**order
    return np.any(np.abs(d) > 1.005 * limit, axis=1)


def near_corner(traj, cycles: np.ndarray, reach_mm: float) -> np.ndarray:
    return np.min(np.linalg.norm(traj.pos_mm[cycles][:, None, :] - CORNERS[None], axis=2), axis=1) <= reach_mm


def test_a_square_in_g64_soft_counts_its_knee_cycles_as_exemptions_by_rule():
    """f = 2.4: the knee rule lets each axis jump by 2.4·a_max·T_ipo in velocity at a 90° knee,
    which shows in the acceleration of the two cycles around the corner (shares α and 1 − α of
    the jump): at least one of them is above a_max, at most both, so 3 to 6 cycles, each exempt
    by MD32310; their jerk is far above j_max, within the (here huge) transition jerk."""
    r = run(SQUARE, "controller.max_accel_ovl_factor=2.4", *[f"axes.{a}.transition_jerk_mm_s3=1e12" for a in "xyz"])
    traj, ax = r.trajectory, r.machine.axes.x
    assert r.stride == 1
    over_a = np.flatnonzero(fd_over(traj, 2, ax.max_accel_mm_s2))
    over_j = np.flatnonzero(fd_over(traj, 3, ax.max_jerk_mm_s3))
    v_knee = 2.4 * ax.max_accel_mm_s2 * r.machine.ipo_cycle_s  # mm/s, the knee cap
    assert np.all(near_corner(traj, over_a, 2 * v_knee * r.machine.ipo_cycle_s))
    assert np.all(near_corner(traj, over_j, 3 * v_knee * r.machine.ipo_cycle_s))
    m = r.metrics
    assert 3 <= m["limit_exemptions"]["knee_MD32310"] == over_a.size <= 6
    assert m["limit_exemptions"]["transition_jerk_MD32432"] == over_j.size > 0
    assert m["limit_violations"] == 0 and m["violations"] == []
    assert m["axis_limit_use"]["acceleration"] > 1.0 and m["axis_limit_use"]["jerk"] > 10.0


def test_knee_jerk_is_judged_against_the_transition_jerk():
    """kx10 as shipped (J_trans = 10·j_max): the knee cycles whose jerk exceeds j_max + J_trans are
    violations of MD32432, the others above j_max exemptions by it."""
    r = run(SQUARE)
    traj, ax = r.trajectory, r.machine.axes.x
    allowance = ax.max_jerk_mm_s3 + ax.transition_jerk_mm_s3
    beyond = fd_over(traj, 3, allowance)
    within = fd_over(traj, 3, ax.max_jerk_mm_s3) & ~beyond
    over_a = fd_over(traj, 2, ax.max_accel_mm_s2)
    m = r.metrics
    assert m["limit_violations"] == np.count_nonzero(beyond)
    assert m["limit_exemptions"] == {"knee_MD32310": np.count_nonzero(over_a),
                                     "transition_jerk_MD32432": np.count_nonzero(within)}
    for v in m["violations"]:
        assert v["quantity"] == "jerk" and v["rule"] == "transition_jerk_MD32432"
        assert v["limit"] == pytest.approx(allowance)
