"""``vcnc path``: summary, CSV export, plot, Er, exit codes."""

import numpy as np
import pytest

from controller.cli.app import main
from controller.cli.console import EXIT_BAD_INPUT, EXIT_OK, EXIT_OUTPUT

PROGRAM = """\
G1 X0 Y0 Z0 F1200
G1 X10
BSPLINE SD=3
X20 Y10
X30 Y0
X40 Y10
X50 Y0
G1 X60
G2 X70 Y10 CR=10
M30
"""


@pytest.fixture
def program(tmp_path):
    p = tmp_path / "part.mpf"
    p.write_text(PROGRAM)
    return p


def test_summary_export_plot_and_error(program, tmp_path, capsys):
    csv, png = tmp_path / "path.csv", tmp_path / "path.png"
    rc = main(["path", str(program), "-m", "kx10", "--set", "controller.bspline_knots=uniform",
               "--step-mm", "0.05", "--export", str(csv), "--plot", str(png), "--error"])
    out = capsys.readouterr().out
    assert rc == EXIT_OK, out
    assert "bspline" in out and "bspline_knots=uniform" in out and "interpolation error Er" in out
    lines = csv.read_text().splitlines()
    assert lines[0] == "s_mm,x_mm,y_mm,z_mm,line"
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert np.all(np.diff(data[:, 0]) > 0) and np.diff(data[:, 0]).max() <= 0.05 + 1e-6
    assert set(data[:, 4].astype(int)) == {2, 4, 5, 6, 7, 8, 9}
    np.testing.assert_allclose(data[-1, 1:4], (70, 10, 0), atol=1e-6)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*.tmp"))


def test_bad_program_is_exit_code_2_with_the_line(tmp_path, capsys):
    bad = tmp_path / "bad.mpf"
    bad.write_text("G1 X0 Y0 F100\nG2 X10 Y0 I3 J0\nM30\n")
    rc = main(["path", str(bad)])
    err = capsys.readouterr().err
    assert rc == EXIT_BAD_INPUT
    assert "bad.mpf:2:" in err and "radius differs" in err


def test_unwritable_output_is_exit_code_3(program, tmp_path, capsys):
    missing_dir = tmp_path / "nope" / "path.csv"
    assert main(["path", str(program), "--export", str(missing_dir)]) == EXIT_OUTPUT
    assert "cannot write" in capsys.readouterr().err


def test_plot_figure_keeps_boundaries_and_curvature_peaks(program):
    from controller.nc import read_program
    from controller.path import build_path
    from controller.path.export import plot_samples

    path = build_path(read_program(program).blocks)
    s, pos, element = plot_samples(path, max_points=50)
    assert np.all(np.isin(path.owner_s_mm, s))
    assert len(s) < 400 and np.all(np.diff(s) > 0)
    fine = path.sample_s(path.length_mm / 20000)
    kappa = np.linalg.norm(path.evaluate(fine, 2)[2], axis=1)
    peak = fine[np.argmax(kappa)]
    assert np.min(np.abs(s - peak)) <= 2 * path.length_mm / 2000


def test_an_unknown_figure_format_is_exit_2_before_any_work(program, tmp_path, capsys):
    assert main(["path", str(program), "--plot", str(tmp_path / "x.jpgx")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "cannot write a figure as '.jpgx' (choose one of:" in err and "png" in err and "Traceback" not in err
    assert not list(tmp_path.glob("x.*"))


@pytest.mark.parametrize("option", ["--plot", "--export"])
def test_an_unwritable_output_is_exit_3(program, option, capsys):
    assert main(["path", str(program), option, "/proc/vcnc/x.png"]) == EXIT_OUTPUT
    assert "cannot write" in capsys.readouterr().err


@pytest.mark.parametrize("option", [["--export", "e.csv"], ["--plot", "e.png"], ["--error"]])
def test_a_program_without_motion_has_no_path_to_export_plot_or_measure(tmp_path, capsys, option):
    """Found by the CLI fuzz test: an empty path's export was an IndexError."""
    prog = tmp_path / "empty.mpf"
    prog.write_text("; nothing but a comment\nG4 F1\n")
    args = [str(tmp_path / a) if a.startswith("e.") else a for a in option]
    assert main(["path", str(prog), *args]) == EXIT_BAD_INPUT
    assert "the program has no motion: no path to export, plot or measure" in capsys.readouterr().err
    assert not list(tmp_path.glob("e.*"))
