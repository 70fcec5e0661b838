"""``vcnc compensate``: the compensated program next to the input, refusals with exit code 2."""

import os

import pytest

from controller import __version__
from controller.cli.app import main
from controller.nc import read_program
from tests.support.spline_parts import is_subsequence, part_program, write_program


@pytest.mark.parametrize("kind_line", ["BSPLINE SD=3", "CSPLINE BTAN ETAN"])
def test_cli_writes_the_compensated_program_next_to_the_input(tmp_path, capsys, kind_line):
    src = write_program(tmp_path, part_program(kind_line), eol="\r\n")
    before = src.read_bytes()
    assert main(["compensate", str(src), "--tolerance", "0.01"]) == 0
    out = tmp_path / "part_comp.mpf"
    assert src.read_bytes() == before and out.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["part.mpf", "part_comp.mpf"]  # no temp file left
    text = out.read_bytes().decode()
    lines = text.split("\r\n")
    assert "\n" not in text.replace("\r\n", "")  # the line endings are kept
    assert lines[0] == "%_N_PART_MPF" and lines[1].startswith("; compensated by: vcnc compensate ")
    assert f"--tolerance 0.01 -o {out} -m kx10  (vcnc {__version__})" in lines[1]
    original = before.decode().split("\r\n")
    kept = [ln for ln in original if not ln.startswith(("N80 ", "N90 ", "N100 ", "N110 ", "N120 "))]
    assert is_subsequence(kept, lines)  # every other line is still there, in order
    if kind_line.startswith("BSPLINE"):
        assert "N100 X4.0000 Y1.2000 Z0.0000 PL=1 ; corner" in lines
    else:
        assert "N100 X4.0000 Y1.2000 Z0.0000 ; corner" in lines
    prog = read_program(out)
    assert len(prog.blocks) > len(read_program(src).blocks)
    report = capsys.readouterr().out
    assert "Er max (µm)" in report and "blocks" in report and "within ε" in report


def test_cli_refuses_to_overwrite_its_input(tmp_path, capsys):
    src = write_program(tmp_path, part_program())
    before = src.read_bytes()
    for target in (str(src), os.path.join(str(tmp_path), ".", "part.mpf")):
        assert main(["compensate", str(src), "-o", target]) == 2
        assert "refusing to overwrite" in capsys.readouterr().err
    link = tmp_path / "link.mpf"
    link.symlink_to(src)
    assert main(["compensate", str(src), "-o", str(link)]) == 2
    assert f"{src}: refusing to overwrite" in capsys.readouterr().err
    assert src.read_bytes() == before


def test_cli_refuses_programs_without_splines(tmp_path, capsys):
    src = write_program(tmp_path, ["G17 G90 G710", "G0 X0 Y0 Z5", "G1 Z0 F4800", "X10", "Y10", "M30"], "lines.mpf")
    assert main(["compensate", str(src)]) == 2
    err = capsys.readouterr().err
    assert f"{src}: no spline blocks" in err and "Traceback" not in err
    akima = write_program(tmp_path, part_program("ASPLINE"), "akima.mpf")
    assert main(["compensate", str(akima)]) == 2
    err = capsys.readouterr().err
    assert f"{akima}: only ASPLINE spline blocks" in err
    assert not (tmp_path / "lines_comp.mpf").exists() and not (tmp_path / "akima_comp.mpf").exists()
    assert main(["compensate", str(tmp_path / "missing.mpf")]) == 2


def test_an_unwritable_output_is_exit_3_before_the_compensation(tmp_path, monkeypatch, capsys):
    import controller.compensation as compensation

    monkeypatch.setattr(compensation, "compensate_program", lambda *a, **k: pytest.fail("compensated first"))
    src = write_program(tmp_path, part_program("BSPLINE SD=3"))
    assert main(["compensate", str(src), "-o", "/proc/vcnc/x.mpf"]) == 3
    assert "cannot write the compensated program there" in capsys.readouterr().err


@pytest.mark.parametrize("tolerance", ["nan", "inf", "-1", "0"])
def test_a_tolerance_that_is_not_a_positive_finite_number_is_exit_2(tmp_path, capsys, tolerance):
    src = write_program(tmp_path, part_program("BSPLINE SD=3"))
    assert main(["compensate", str(src), "--tolerance", tolerance]) == 2
    assert "must be a positive finite number" in capsys.readouterr().err
