"""``vcnc check``: the path's exact bounding box, arc radii refused like simulate, software limits,
escaped user text, binary files refused with one message, endless loops within 2 s."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from controller.cli.app import main
from controller.nc import read_program
from controller.path import PathSettings, build_path
from machine_models import load_machine

REPO = Path(__file__).resolve().parents[2]


def test_the_bounding_box_is_the_exact_one_of_the_path(capsys):
    """programs/sample.mpf: its CSPLINE dips 0.97 mm below the programmed Z0."""
    assert main(["check", str(REPO / "programs" / "sample.mpf")]) == 0
    out = capsys.readouterr().out
    prog = read_program(REPO / "programs" / "sample.mpf")
    lo, hi = build_path(prog.blocks, PathSettings.from_machine(load_machine("kx10"))).bounding_box()
    line = next(t for t in out.splitlines() if "bounding box of the path" in t)
    assert line.endswith("  ".join(f"{a} {lo[i]:.4f} .. {hi[i]:.4f}" for i, a in enumerate("XYZ")))
    assert lo[2] < -0.97 and min(b.end_mm[2] for b in prog.blocks) == 0.0  # below every programmed point
    assert "software limits of kx10: the path stays within the travel" in out


def test_an_impossible_arc_radius_is_refused_as_simulate_refuses_it(tmp_path, capsys):
    prog = tmp_path / "arc.mpf"
    prog.write_text("G1 X0 Y0 F1000\nG2 X20 Y0 CR=5\n")
    assert main(["check", str(prog)]) == 2
    check_err = capsys.readouterr().err
    assert main(["simulate", str(prog)]) == 2
    assert capsys.readouterr().err == check_err
    assert "arc.mpf:2:1: error: G2 radius 5 mm is too small" in check_err


def test_a_path_outside_the_travel_is_reported_with_its_line(tmp_path, capsys):
    prog = tmp_path / "far.mpf"
    prog.write_text("G1 X390 F3000\nG3 X390 Y20 CR=-10.5\nG1 X0\n")  # the arc bulges to X 403.7
    assert main(["check", str(prog)]) == 0
    out = capsys.readouterr().out
    assert "line 2: the path reaches X 403.702 mm, above the software limit max_mm = 400 mm of axis X" in out
    assert main(["check", str(prog), "--set", "axes.x.max_mm=500"]) == 0
    assert "stays within the travel" in capsys.readouterr().out


def test_user_text_is_printed_as_typed(tmp_path, capsys):
    prog = tmp_path / "[bold]x[red] :b:.mpf"
    prog.write_text("G1 X1 F100\nL54\n")  # L54: a warned no-op (G54 is a modelled work offset now)
    assert main(["check", str(prog)]) == 0
    out = capsys.readouterr().out
    assert str(prog) + ": 1 blocks" in out and out.count("[bold]x[red] :b:.mpf") >= 2  # title and warning


@pytest.mark.parametrize("data", [bytes(range(256)) * 40, b"\x89PNG\r\n\x1a\n" + b"\x00" * 100,
                                  "G1 X1 F100\n".encode("utf-16"), b"G1 X1 F100\n" * 10 + b"\x1b[2J\x07\n"])
def test_a_binary_file_is_refused_with_one_message_and_no_control_bytes(tmp_path, capsys, data):
    prog = tmp_path / "bin.nc"
    prog.write_bytes(data)
    code = main(["check", str(prog)])
    captured = capsys.readouterr()
    if data.startswith(b"\x89PNG"):  # Ctrl-Z ends the text before the NULs: one line "\x89PNG"
        assert code == 2 and "error" in captured.err
    else:
        assert code == 2 and captured.err.count("error:") == 1
        assert "not an NC program: control character" in captured.err
    assert not any(ch < " " and ch not in "\n" for ch in captured.err + captured.out)


@pytest.mark.parametrize("text, name", [
    ("N10 G1 X1 F1000\nLBL1:\nG1 X2\nG1 X1\nGOTOB LBL1\nM30\n", "gotob.mpf"),
    ("N10 G1 F1000\nWHILE 1\nG1 X1\nENDWHILE\nM30\n", "while.mpf"),
    ("N10 G1 F1000\nLBL1:\nGOTOB LBL1\nM30\n", "nomotion.mpf"),
    ("O1\nG1 X1 F1000\nN10 G1 X2\nGOTO 10\nM30\n", "goto.nc"),
    ("N10 G1 F1000\nR1=0\nLBL1:\nR1=R1+1\nG1 X=R1/1000\nGOTOB LBL1\nM30\n", "counter.mpf"),
])
def test_endless_loops_are_errors_within_2_s(tmp_path, capsys, text, name):
    """A loop back into the same state at once; a counter without an end at the loop limit,
    within 2 s of reading (CPU time, not the wall clock of a busy CI machine)."""
    prog = tmp_path / name
    prog.write_text(text)
    t0 = time.process_time()
    assert main(["check", str(prog)]) == 2
    cpu_s = time.process_time() - t0
    err = capsys.readouterr().err
    assert err.count("error: endless loop") == 1 and f"{name}:" in err
    assert cpu_s < 2.0


def test_check_builds_the_path_in_the_machines_frame(tmp_path, capsys):
    """check reads the program as simulate does: the work offsets of the model (or --set) shift it."""
    prog = tmp_path / "wo.nc"
    prog.write_text("G0 G90 G54 X1. Y1.\nG1 X2. F100.\n")
    assert main(["check", str(prog), "--set", "work_offsets.G54=[100.0, 50.0, 0.0]"]) == 0
    out = capsys.readouterr().out
    assert "X 0.0000 .. 102.0000" in out and "Y 0.0000 .. 51.0000" in out
