"""``vcnc sweep``: its files and recommendation, and its refusals (exit 2 before any simulation)."""

import json

import pytest

from controller.cli.app import main


def test_outputs_and_recommendation_files(spline_part, tmp_path):
    out = tmp_path / "out"
    assert main(["sweep", str(spline_part), "-p", "compensation.tolerance=0.005,0.05", "-p",
                 "controller.lookahead_blocks=50", "--workers", "1", "--target-error", "0.02", "-o", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["cache", "param_compensation.tolerance.png", "param_controller.lookahead_blocks.png",
                     "pareto.png", "recommendation.json", "sweep.csv", "sweep.json"]
    rec = json.loads((out / "recommendation.json").read_text())
    doc = json.loads((out / "sweep.json").read_text())
    assert rec["found"] and rec["recommended"]["parameters"]["compensation.tolerance"] == 0.005
    assert rec["error_metric"] == doc["error_metric"] == "max_total_error_mm"
    assert rec["recommended"]["commands"][0].startswith("vcnc compensate ")
    assert [p["index"] for p in doc["points"]] == [0, 1] and doc["recommended_index"] == 0
    assert not list(out.glob(".*.tmp")) and not list((out / "cache").glob(".*"))  # no temporary files left


@pytest.mark.parametrize("params, message", [
    (["controller.lookahed_blocks=10,50"], "did you mean 'lookahead_blocks'"),
    (["controller.lookahead_blocks=0,10"], "must be between 1 and 10000"),
    (["controller.lookahead_blocks=10.5,20"], "must be an integer"),
    (["drives.x.feedforward=1:2:3"], "must be true or false"),
    (["nosuch.table=1,2"], "unknown key"),
    (["compensation.tolerance=0.0001,0.01"], "at least 0.001 mm"),
    (["controller.lookahead_blocks=10,20", "controller.lookahead_blocks=30"], "swept twice"),
    (["controller.lookahead_blocks=1:2"], "a range is START:STOP:COUNT"),
    ([], "give at least one --param"),
])
def test_bad_parameters_exit_2_before_any_work(spline_part, tmp_path, capsys, params, message):
    out = tmp_path / "out"
    args = ["sweep", str(spline_part), "-o", str(out)] + [a for p in params for a in ("--param", p)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()  # nothing started


def test_tolerance_on_a_program_without_splines_is_refused(linear_part, tmp_path, capsys):
    assert main(["sweep", str(linear_part), "-p", "compensation.tolerance=0.01,0.02", "-o", str(tmp_path / "o")]) == 2
    assert "has no BSPLINE or CSPLINE blocks" in capsys.readouterr().err


def test_a_parameter_also_fixed_with_set_is_refused(linear_part, tmp_path, capsys):
    assert main(["sweep", str(linear_part), "-p", "controller.lookahead_blocks=10,20", "--set",
                 "controller.lookahead_blocks=5", "-o", str(tmp_path / "o")]) == 2
    assert "also fixed with --set" in capsys.readouterr().err


def test_dask_missing_is_a_clear_error(linear_part, tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails as if not installed
    assert main(["sweep", str(linear_part), "-p", "controller.lookahead_blocks=10,20", "--scheduler",
                 "tcp://127.0.0.1:1", "-o", str(tmp_path / "o")]) == 2
    assert "pip install 'vcnc[dask]'" in capsys.readouterr().err


def test_a_sweep_without_a_simulated_point_writes_its_tables_and_exits_2(linear_part, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(linear_part), "-p", "controller.ipo_cycle_s=0.01", "-p", "drives.x.kv_1_s=60",
                 "-o", str(out)]) == 2
    assert "no point could be simulated" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["cache", "sweep.csv", "sweep.json"]


def test_some_failed_points_exit_1_with_every_table_written(linear_part, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(linear_part), "-p", "controller.ipo_cycle_s=0.002,0.01", "-p", "drives.x.kv_1_s=60",
                 "--workers", "1", "-o", str(out)]) == 1
    printed = capsys.readouterr().out
    assert "2 points: 2 computed, 0 from the cache, 1 failed" in printed
    assert {"sweep.csv", "sweep.json", "pareto.png"} <= {p.name for p in out.iterdir()}


def test_parameter_text_is_printed_as_typed(spline_part, tmp_path, capsys):
    assert main(["sweep", str(spline_part), "--param", "k=a:b:c", "-o", str(tmp_path / "o")]) == 2
    assert "--param 'k=a:b:c'" in capsys.readouterr().err  # not "a🅱c" (a terminal emoji code)


def test_an_integer_range_that_rounds_to_repeats_is_exit_2(spline_part, tmp_path, capsys):
    assert main(["sweep", str(spline_part), "--param", "controller.lookahead_blocks=1:2:3", "-o",
                 str(tmp_path / "o")]) == 2
    assert "round to 1, 2, 2" in capsys.readouterr().err


def test_an_unwritable_out_is_exit_3_before_any_work(spline_part, capsys):
    assert main(["sweep", str(spline_part), "--param", "controller.lookahead_blocks=2,3", "-o", "/proc/x"]) == 3
    assert "/proc/x: cannot write the results there" in capsys.readouterr().err
