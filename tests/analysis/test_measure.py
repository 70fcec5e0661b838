"""measure_run: one synthetic run through every measure (circle, chord polygon, shrunk actual)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from controller.analysis.tables import comparison_table, write_json
from controller.nearest import Curve
from controller.analysis.measure import RunArrays, measure_run
from controller.planner.types import LimitReason
from controller.analysis import plots
from controller.analysis.html_report import write_report
from controller.analysis.error_profiles import contour_error, deviation_profile, local_deviation
from controller.nearest import project, project_local, project_to_polyline

R_MM, F_MM_S, DT = 10.0, 50.0, 0.001
NAMES = {int(r): r.name for r in LimitReason}


def on_circle(radius_mm, s_mm):
    phi = np.asarray(s_mm) / R_MM
    return np.column_stack([radius_mm * np.cos(phi), radius_mm * np.sin(phi), np.zeros_like(phi)])


def run_on_circle(shrink_mm: float = 0.003):
    length = 2 * np.pi * R_MM
    ramp_s = 0.1
    cruise_s = (length - F_MM_S * ramp_s) / F_MM_S  # two ramps of ramp_s at a = F / ramp_s
    t = np.arange(int(round((cruise_s + 2 * ramp_s) / DT)) + 1) * DT
    v = F_MM_S * np.clip(np.minimum(t, t[-1] - t) / ramp_s, 0.0, 1.0)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * DT)])
    s *= length / s[-1]  # end exactly at the start point
    cmd = on_circle(R_MM, s)
    act = on_circle(R_MM - shrink_mm, s)
    binding = np.where(v < 0.99 * F_MM_S, int(LimitReason.STOP), int(LimitReason.FEED))
    line = 1 + (s // (length / 72)).astype(int)
    return RunArrays(t, s, cmd, v, line, act_mm=act, feed_prog_mm_s=np.full(t.size, F_MM_S),
                     binding=binding, names=NAMES)


def test_measure_run_on_a_circle(tmp_path):
    run = run_on_circle()
    s_path = np.linspace(0.0, 2 * np.pi * R_MM, 5001)
    path = Curve.from_samples(s_path, on_circle(R_MM, s_path), 1 + (s_path // (2 * np.pi * R_MM / 72)).astype(int),
                              lambda s: on_circle(R_MM, s))
    theta = np.linspace(0.0, 2 * np.pi, 73)
    cam = Curve.from_points(on_circle(R_MM, theta * R_MM), np.arange(73))
    m = measure_run(run, path=path, cam=cam, contour_window_mm=1.0)
    sagitta = R_MM * (1 - np.cos(np.pi / 72))
    assert m.interpolation.stats().max_mm == pytest.approx(sagitta, abs=1e-6)
    assert np.max(np.abs(m.contour.error_mm - 0.003)) < 1e-6
    assert m.following.max_abs_mm[0] == pytest.approx(0.003, abs=1e-6)
    # actual vs CAM polygon: 3 µm inside the circle, the polygon is up to the sagitta inside too
    assert m.total.stats().max_mm == pytest.approx(sagitta - 0.003, abs=1e-5)
    assert m.slowdown.cycle.ratio == pytest.approx(run.t_s[-1] / (2 * np.pi * R_MM / F_MM_S), rel=1e-3)
    assert m.slowdown.dips.count == 0
    assert m.slowdown.slowest_zones[0].binding == "STOP"
    # |a|² = (dv/dt)² + (v²/R)²: the ramps' tangential part plus the centripetal part
    v = run.feed_mm_s
    expected = np.sqrt(np.mean(np.gradient(v, DT) ** 2 + (v**2 / R_MM) ** 2))
    assert m.surface.acc_rms_norm_mm_s2 == pytest.approx(expected, rel=0.02)
    summary = m.summary()
    data = json.loads(write_json(tmp_path / "metrics.json", summary).read_text())
    assert data["er"]["max_mm"] == pytest.approx(sagitta, abs=1e-6)
    assert data["feed"]["binding_time_share"]["STOP"] > 0
    rows = comparison_table([summary, summary], ["a", "b"])
    assert {r["metric"] for r in rows} >= {"er.max_mm", "cycle.ratio", "surface.feed_cv", "following.max_abs_mm.x"}


def test_measure_run_without_path_or_actual():
    run = run_on_circle()
    bare = RunArrays(run.t_s, run.s_mm, run.pos_mm, run.feed_mm_s, run.line, feed_prog_mm_s=run.feed_prog_mm_s)
    m = measure_run(bare)
    assert m.interpolation is None and m.contour is None and m.total is None and m.following is None
    assert "er" not in m.summary() and m.summary()["cycle"].actual_s > 0
    # contour error against the set-point polyline when no path is given
    m2 = measure_run(run)
    assert np.max(np.abs(m2.contour.error_mm - 0.003)) < 2e-5  # + chord sag of one IPO step


def test_run_arrays_validate_shapes():
    with pytest.raises(ValueError, match="pos_mm"):
        RunArrays(np.arange(5.0), np.arange(5.0), np.zeros((5, 2)), np.ones(5), np.ones(5), feed_prog_mm_s=np.ones(5))
    with pytest.raises(ValueError, match="feed_prog_mm_s"):
        RunArrays(np.arange(5.0), np.arange(5.0), np.zeros((5, 3)), np.ones(5), np.ones(5))


def test_run_figures(tmp_path):

    run = run_on_circle()
    theta = np.linspace(0.0, 2 * np.pi, 73)
    cam = Curve.from_points(on_circle(R_MM, theta * R_MM), np.arange(73))
    m = measure_run(run, cam=cam)
    figures = plots.run_figures("circle", run, m, cam=cam, tolerance_mm=0.025)
    assert [c for c, _ in figures] == ["circle: paths and worst zones", "circle: errors along the path",
                                       "circle: feed and binding limit", "circle: feed histogram"]
    out = write_report(tmp_path / "report.html", "circle", {"metrics": comparison_table([m.summary()], ["circle"])},
                       figures, {"cycle_s": DT}, "pytest", "0")
    assert out.read_text().count("<img ") == 4


def test_measure_run_is_its_local_measures_and_their_distances_are_the_global_ones():
    # measure_run = the separate local measures (homes: the CAM points' global feet on the path,
    # made non-decreasing); on this circle, which retraces nothing, every distance is the global
    # one (the closing point s = 0 = 2πR is only placed at its own pass: sorted errors compared)

    run = run_on_circle()
    rng = np.random.default_rng(8)
    act = run.act_mm + rng.normal(0.0, 0.002, run.act_mm.shape)
    run = RunArrays(run.t_s, run.s_mm, run.pos_mm, run.feed_mm_s, run.line, act_mm=act,
                    feed_prog_mm_s=run.feed_prog_mm_s, binding=run.binding, names=NAMES)
    s_path = np.linspace(0.0, 2 * np.pi * R_MM, 3001)
    path = Curve.from_samples(s_path, on_circle(R_MM, s_path), 1 + (s_path // 1.0).astype(int),
                              lambda s: on_circle(R_MM, s))
    theta = np.linspace(0.0, 2 * np.pi, 145)
    cam = Curve.from_points(on_circle(R_MM, theta * R_MM) + [0.0, 0.0, 0.001], np.arange(145))
    m = measure_run(run, path=path, cam=cam)
    home = np.maximum.accumulate(project(cam.pos_mm, path).s_mm)
    er, on_path = local_deviation(path, cam.as_polyline(), home)
    contour = contour_error(run.act_mm, path, run.s_mm, run.line)
    for got, want in ((m.interpolation, er), (m.contour, contour)):
        for name in ("s_mm", "error_mm", "line", "ref_s_mm"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
    fwd = project_local(run.act_mm, cam.as_polyline(), np.interp(run.s_mm, home, cam.s_mm))
    back = project_local(cam.pos_mm, Curve.from_samples(run.s_mm, act, run.line), on_path.s_mm)
    np.testing.assert_array_equal(np.sort(m.total.error_mm), np.sort(np.r_[fwd.distance_mm, back.distance_mm]))
    assert m.total.error_mm.size == run.t_s.size + cam.s_mm.size
    # the global distances (k-d tree searches): the same, except at the closing point, where the
    # path's other end is the other pass (samples within 0.1 mm of it left out)
    length = 2 * np.pi * R_MM

    def inner(profile_s, values):
        keep = (profile_s > 0.1) & (profile_s < length - 0.1)
        return np.sort(np.asarray(values)[keep])

    glob_er = deviation_profile(path, cam.as_polyline())
    np.testing.assert_allclose(inner(m.interpolation.s_mm, m.interpolation.error_mm),
                               inner(glob_er.s_mm, glob_er.error_mm), rtol=0, atol=1e-12)
    glob = project(run.act_mm, path)
    keep = (run.s_mm > 0.1) & (run.s_mm < length - 0.1)
    assert keep.sum() > 0.9 * keep.size
    np.testing.assert_allclose(m.contour.error_mm[keep], glob.distance_mm[keep], rtol=0, atol=1e-12)
    assert np.all(m.contour.error_mm >= glob.distance_mm - 1e-12)  # elsewhere: the own pass, farther
    glob_fwd = project_to_polyline(run.act_mm, cam.as_polyline()).distance_mm
    np.testing.assert_allclose(fwd.distance_mm[keep], glob_fwd[keep], rtol=0, atol=1e-12)
