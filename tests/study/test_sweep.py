"""The sweep (controller.study.sweep_*): parameter specs, grid and samples, cache keys, Pareto front,
recommendation, failing points (``vcnc sweep``: tests/cli/test_sweep.py)."""

import json

import pytest

from controller.compensation import ER_MARGIN_MM
from controller.errors import CncError
from controller.nc import read_program
from controller.study.sweep_report import csv_text, error_metric, pareto_front, recommend, rows
from controller.study.sweep_run import PointResult, run_sweep
from controller.study.sweep_spec import _chosen_indices, parse_param, plan_sweep, point_key


# -- parameter specs -----------------------------------------------------------------------


def test_linear_range_includes_both_ends_with_round_values():
    spec = parse_param("compensation.tolerance=0.01:0.05:5")
    assert spec.values == (0.01, 0.02, 0.03, 0.04, 0.05) and spec.spacing == "linear"


def test_log_range_is_geometric():
    spec = parse_param("axes.x.max_jerk_mm_s3=log:1000:100000:3")
    assert spec.values == (1000.0, 10000.0, 100000.0) and spec.log


def test_list_values_are_read_as_toml():
    assert parse_param("controller.bspline_knots=chord,uniform").values == ("chord", "uniform")
    assert parse_param("drives.x.feedforward=true,false").values == (True, False)
    assert parse_param("controller.lookahead_blocks=10, 50,100").values == (10, 50, 100)


@pytest.mark.parametrize("text, message", [
    ("controller.lookahead_blocks", "expected NAME=START:STOP:COUNT"),
    ("lookahead_blocks=10,20", "bad name"),
    ("controller.lookahead_blocks=1:2", "a range is START:STOP:COUNT"),
    ("controller.lookahead_blocks=1:2:0", "COUNT must be at least 1"),
    ("controller.lookahead_blocks=1:2:x", "COUNT must be an integer"),
    ("controller.lookahead_blocks=a:2:3", "range bounds must be numbers"),
    ("axes.x.max_jerk_mm_s3=log:0:10:3", "log range needs START and STOP > 0"),
    ("controller.lookahead_blocks=10,,20", "empty value"),
])
def test_bad_param_syntax_is_named(text, message):
    with pytest.raises(CncError, match=message):
        parse_param(text)


def test_values_are_typed_after_the_machine_file(spline_part):
    sweep = plan_sweep(spline_part, "kx10", ["controller.lookahead_blocks=10:40:4", "axes.x.max_accel_mm_s2=2000,3000"])
    la, acc = sweep.params
    assert la.values == (10, 20, 30, 40) and all(type(v) is int for v in la.values)
    assert acc.values == (2000.0, 3000.0) and all(type(v) is float for v in acc.values)
    assert [p.params for p in sweep.points[:2]] == [
        {"controller.lookahead_blocks": 10, "axes.x.max_accel_mm_s2": 2000.0},
        {"controller.lookahead_blocks": 10, "axes.x.max_accel_mm_s2": 3000.0}]  # first parameter varies slowest
    assert sweep.points[0].overrides == ("controller.lookahead_blocks=10", "axes.x.max_accel_mm_s2=2000.0")


def test_an_integer_range_whose_rounded_values_repeat_is_an_error(spline_part):
    """1:3:5 is 1, 1.5, 2, 2.5, 3: rounded 1, 2, 2, 2, 3 would run 3 points for 5 asked (issue 16)."""
    with pytest.raises(CncError, match=r"round to 1, 2, 2, 2, 3; ask for fewer points"):
        plan_sweep(spline_part, "kx10", ["controller.lookahead_blocks=1:3:5"])
    assert plan_sweep(spline_part, "kx10", ["controller.lookahead_blocks=1:3:3"]).params[0].values == (1, 2, 3)
    assert plan_sweep(spline_part, "kx10", ["controller.lookahead_blocks=1:10:4"]).params[0].values == (1, 4, 7, 10)


def test_samples_are_distinct_seeded_and_in_grid_order():
    a, size = _chosen_indices([12, 3, 5], 10, seed=7)
    assert size == 180 and len(set(a)) == 10 and a == sorted(a)
    assert _chosen_indices([12, 3, 5], 10, seed=7)[0] == a
    assert _chosen_indices([12, 3, 5], 10, seed=8)[0] != a
    assert _chosen_indices([2, 2], 10, seed=0)[0] == [0, 1, 2, 3]  # more samples than points: the grid


def test_cache_key_depends_on_what_determines_the_result():
    machine = {"controller": {"lookahead_blocks": 100}}
    key = point_key("abc", machine, {"a.b": 1, "c.d": 0.5}, 0.25)
    assert key == point_key("abc", machine, {"c.d": 0.5, "a.b": 1}, 0.25)  # order of --param does not matter
    assert len({key, point_key("abd", machine, {"a.b": 1, "c.d": 0.5}, 0.25),
                point_key("abc", {"controller": {"lookahead_blocks": 99}}, {"a.b": 1, "c.d": 0.5}, 0.25),
                point_key("abc", machine, {"a.b": 2, "c.d": 0.5}, 0.25),
                point_key("abc", machine, {"a.b": 1, "c.d": 0.5}, 0.5),
                point_key("abc", machine, {"a.b": 1, "c.d": 0.5}, 0.25, code="other source")}) == 6


def test_a_worker_with_other_code_loses_its_point_which_is_not_cached(linear_part, tmp_path):
    import dataclasses

    sweep = plan_sweep(linear_part, "kx10", ["controller.lookahead_blocks=7"])
    assert len(sweep.code_fingerprint) == 64
    foreign = dataclasses.replace(sweep, code_fingerprint="0" * 64)
    result = run_sweep(foreign, tmp_path / "out", workers=1)
    assert result.points[0].status == "lost" and "other vcnc code" in result.points[0].error
    assert not (tmp_path / "out" / "cache").exists() or not list((tmp_path / "out" / "cache").iterdir())


# -- Pareto front and recommendation ---------------------------------------------------------


def _result(index, time_s, error_mm, status="ok"):
    metrics = {"cycle_time_s": time_s, "max_total_error_mm": error_mm} if status == "ok" else {}
    return PointResult(index, (("p.q", index),), f"k{index}", status, metrics, "" if status == "ok" else "bad")


def test_pareto_front_keeps_the_non_dominated_points_fastest_first():
    points = (_result(0, 5.0, 0.05), _result(1, 6.0, 0.02), _result(2, 6.5, 0.03), _result(3, 8.0, 0.01),
              _result(4, 5.0, 0.05), _result(5, 4.0, 0.0, status="error"))
    assert pareto_front(points, "max_total_error_mm") == (0, 1, 3)  # 2 is dominated by 1, 4 ties 0 (later)


def test_recommendation_is_the_fastest_point_within_the_target():
    points = (_result(0, 5.0, 0.05), _result(1, 6.0, 0.02), _result(2, 6.0, 0.015), _result(3, 8.0, 0.01))
    rec = recommend(points, 0.025, "max_total_error_mm")
    assert rec.point.index == 2 and rec.closest.index == 3  # equal time: the smaller error
    none = recommend(points, 0.005, "max_total_error_mm")
    assert none.point is None and none.closest.index == 3


def test_error_metric_falls_back_to_the_contour_error():
    with_total = (_result(0, 5.0, 0.05),)
    without = (PointResult(0, (), "k", "ok", {"cycle_time_s": 1.0, "max_contour_error_mm": 0.01}),)
    assert error_metric(with_total) == "max_total_error_mm"
    assert error_metric(without) == "max_contour_error_mm"


# -- running points --------------------------------------------------------------------------


# each value is valid alone (checked up front), but ipo_cycle_s·kv_1_s = 0.01·60 > 0.5 together
REFUSED_PAIR = ["controller.ipo_cycle_s=0.002,0.01", "drives.x.kv_1_s=30,60"]


def test_a_refused_combination_is_recorded_and_the_sweep_goes_on(linear_part, tmp_path):
    sweep = plan_sweep(linear_part, "kx10", REFUSED_PAIR)
    result = run_sweep(sweep, tmp_path / "out", workers=1)
    status = [p.status for p in result.points]
    assert status == ["ok", "ok", "ok", "error"]
    bad = result.points[3]
    assert "too long for [drives.x] kv_1_s" in bad.error and bad.metrics == {}
    cached = json.loads((tmp_path / "out" / "cache" / f"{bad.key}.json").read_text())
    assert cached["status"] == "error" and cached["parameters"] == dict(bad.values)
    columns, table = rows(result, pareto_front(result.points, error_metric(result.points)))
    text = csv_text(columns, table)
    assert text.splitlines()[0].startswith("index,controller.ipo_cycle_s,drives.x.kv_1_s,status,pareto,"
                                           "cycle_time_s,slowdown")
    assert text.splitlines()[4].split(",")[3] == "error"


def test_an_internal_error_is_a_crash_with_its_traceback(linear_part, tmp_path, monkeypatch):
    from controller.study import sweep_run

    real = sweep_run.simulate

    def flaky(program, machine, **kw):
        if machine.controller.lookahead_blocks == 7:
            raise ZeroDivisionError("boom")
        return real(program, machine, **kw)

    monkeypatch.setattr(sweep_run, "simulate", flaky)
    sweep = plan_sweep(linear_part, "kx10", ["controller.lookahead_blocks=7,8"])
    result = run_sweep(sweep, tmp_path / "out", workers=1)
    assert [p.status for p in result.points] == ["crash", "ok"]
    assert result.points[0].error == "internal error: ZeroDivisionError: boom"
    cached = json.loads((tmp_path / "out" / "cache" / f"{result.points[0].key}.json").read_text())
    assert "ZeroDivisionError" in cached["traceback"]


def test_compensation_tolerance_changes_the_program(spline_part, tmp_path):
    sweep = plan_sweep(spline_part, "kx10", ["compensation.tolerance=0.005,0.05"])
    result = run_sweep(sweep, tmp_path / "out", workers=1)
    fine, coarse = result.points
    assert fine.ok and coarse.ok
    er_fine, er_coarse = fine.metrics["max_er_error_mm"], coarse.metrics["max_er_error_mm"]
    assert er_fine <= 0.005 + ER_MARGIN_MM < er_coarse <= 0.05 + ER_MARGIN_MM
    # the compensated programs differ, and so do their cycle times (with the exact axis limits the
    # finer tolerance is no longer the slower one: 1.162 s at 0.005 mm against 1.188 s at 0.05 mm)
    assert fine.metrics["cycle_time_s"] != coarse.metrics["cycle_time_s"]
    assert fine.metrics["blocks"] > len(read_program(spline_part).blocks)  # nodes were inserted
    assert fine.metrics["compensation_unresolved"] == 0


def test_labels_use_the_shortest_names_that_tell_parameters_apart():
    from controller.study.sweep_spec import label

    assert label((("compensation.tolerance", 0.01), ("controller.lookahead_blocks", 50))) == \
        "tolerance=0.01 lookahead_blocks=50"
    assert label((("axes.x.max_jerk_mm_s3", 5e4), ("axes.y.max_jerk_mm_s3", 4e4))) == \
        "x.max_jerk_mm_s3=50000 y.max_jerk_mm_s3=40000"
