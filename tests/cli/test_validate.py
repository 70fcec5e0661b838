"""``vcnc validate``: the table, validation.json, figures and report; exit 2 for a log of another
program, 3 for an unwritable output."""

from __future__ import annotations

import json

import pytest

from controller.cli.app import main
from machine_models import load_machine
from tests.validation.synthetic import run_events, shdr_text, simulated_log

PROGRAM = "%\nO0001\nG0X10.Y5.S8000M3\nG1X30.F1200.\nG2X40.Y15.R10.\nG1Y30.\nG0Z20.\nM30\n%\n"


@pytest.fixture
def files(tmp_path):
    prog = tmp_path / "p.nc"
    prog.write_text(PROGRAM)
    text, cycle = simulated_log(prog, load_machine("kx10"))
    log = tmp_path / "run.shdr.txt"
    log.write_text(text)
    return prog, log, cycle


def test_validate_writes_json_figures_and_a_self_contained_report(tmp_path, files, capsys):
    prog, log, cycle = files
    out = tmp_path / "out"
    assert main(["validate", str(prog), str(log), "-m", "kx10", "--out", str(out), "--report"]) == 0
    d = json.loads((out / "validation.json").read_text())
    ipo = load_machine("kx10").ipo_cycle_s
    assert 0 <= d["predicted_cycle_time_s"] - d["measured_cycle_time_s"] < ipo  # (cycle time: whole IPO cycles)
    assert d["predicted_cycle_time_s"] == cycle
    assert d["share_within_10pct"] == 1.0 and d["override_replay"] is True
    for name in ("cumulative_time.png", "feed_time.png"):
        assert (out / name).stat().st_size > 5000
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and "http://" not in html and "https://" not in html
    assert not list(out.glob(".*.tmp"))
    text = capsys.readouterr().out
    assert "blocks within 10 %" in text and "time by category" in text and "results written" in text


def test_no_replay_and_the_default_machine(files, capsys):
    prog, log, _ = files
    assert main(["validate", str(prog), str(log), "--no-replay"]) == 0
    assert "not replayed" in capsys.readouterr().out


def test_a_log_of_another_program_is_exit_2(tmp_path, files, capsys):
    prog, _, _ = files
    other = tmp_path / "other.shdr"
    other.write_text(shdr_text(run_events([(1.0, 3), (2.0, 500)], 3.0)))
    assert main(["validate", str(prog), str(other)]) == 2
    err = capsys.readouterr().err
    assert f"{other}:3: Block_Number 500 is beyond the 9 lines of {prog}" in err and "Traceback" not in err
    missing = tmp_path / "none.shdr"
    assert main(["validate", str(prog), str(missing)]) == 2
    assert "no such log file" in capsys.readouterr().err


def test_an_unwritable_output_is_exit_3(tmp_path, files, capsys):
    prog, log, _ = files
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["validate", str(prog), str(log), "--out", str(blocker / "sub")]) == 3
    assert "cannot write" in capsys.readouterr().err


def test_the_tables_fit_80_columns_with_whole_header_words(tmp_path, files, capsys, monkeypatch):
    prog, log, _ = files
    monkeypatch.setenv("COLUMNS", "80")
    long_log = tmp_path / "box_op2_front_with_a_long_name.run10.shdr.txt"  # a NIST-like log name
    long_log.write_text(log.read_text())
    assert main(["validate", str(prog), str(long_log), "-m", "kx10"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert max(len(line) for line in lines) <= 80
    header = next(line for line in lines if "log#run" in line)
    assert all(word in header for word in ("measured", "predicted", "error %", "used"))
