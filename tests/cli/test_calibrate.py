"""``vcnc calibrate``: programs followed by their logs, the fitted TOML, exit 2 for bad inputs."""

from __future__ import annotations

import tomllib

import pytest

from controller.cli.app import main
from controller.cli.calibrate import group_inputs
from controller.errors import CncError
from machine_models import machine_from_dict
from tests.validation.test_calibrate import case_files  # noqa: F401 (the fixture: a log of a known acceleration)


def test_calibrate_writes_the_fitted_model(tmp_path, case_files, capsys):
    prog, log = case_files
    out = tmp_path / "fitted.toml"
    assert main(["calibrate", str(prog), str(log), "-m", "kx10", "--fit", "axes.*.max_accel_mm_s2",
                 "--set", "controller.lookahead_blocks=50", "-o", str(out)]) == 0
    model = machine_from_dict(tomllib.loads(out.read_text()))
    assert model.axes.x.max_accel_mm_s2 == pytest.approx(1500, rel=1e-3) and model.controller.lookahead_blocks == 50
    assert "fitted on acc.nc (acc.shdr#1)" in out.read_text() and "--set when calibrated" in out.read_text()
    text = capsys.readouterr().out
    assert "axes.*.max_accel_mm_s2" in text and "residual per program" in text and "fitted model written" in text


def test_inputs_are_programs_each_followed_by_its_logs(tmp_path, case_files):
    prog, log = case_files
    assert group_inputs([prog, log, log, prog, log]) == [(prog, [log, log]), (prog, [log])]
    for items, message in [([log, prog], "must follow the NC program"), ([prog], "no log follows"),
                           ([prog, log, prog], "no log follows"), ([tmp_path / "none"], "no such file")]:
        with pytest.raises(CncError, match=message):
            group_inputs(items)


def test_bad_inputs_are_exit_2(tmp_path, case_files, capsys):
    prog, log = case_files
    out = tmp_path / "m.toml"
    assert main(["calibrate", str(prog), str(log), "--fit", "controller.lookahead_blocks", "-o", str(out)]) == 2
    assert "not a continuous number" in capsys.readouterr().err
    assert main(["calibrate", str(log), str(prog), "--fit", "axes.x.max_accel_mm_s2", "-o", str(out)]) == 2
    assert not out.exists()
