"""Property: whatever the command line and the files, ``vcnc`` ends with a documented exit code,
prints no traceback and leaves no half-written file.

Hypothesis draws a command (check, path, simulate, compare, sweep, compensate, testpiece,
machine, --version/--help), its options with good and bad values (NaN, inf, huge, negative,
markup and emoji codes, unwritable and impossible paths) and the files it reads (NC programs
made of good lines, broken lines, huge numbers, endless loops, control characters and binary
junk; reference CSVs; machine files).  Each example runs ``controller.cli.app.main`` in this
process in a fresh folder and asserts:

* the exit code is 0, 2, 3 or 130, or 1 where it is documented (``--strict``, ``sweep``);
* the output holds no "Traceback" (a bug would be exit 4 with one);
* no temporary file is left (``.*.tmp``), and a command that fails before its work (exit 2
  or 3) wrote no result file (the one documented exception: a sweep whose every point failed
  writes its tables, then exits 2).

Profile ``ci``: the examples of ``tests/conftest.py`` (well under 30 s); ``HYPOTHESIS_PROFILE=thorough``
for 2,000.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, event, given, settings, strategies as st

from controller.cli.app import main

GOOD_LINES = ["G1 X10 Y5 F3000", "G0 X0 Y0 Z5", "G1 Z0 F1200", "G91 G2 X10 Y0 CR=5 G90", "G91 G3 X-4 Y4 I-4 J0 G90",
              "G1 X12.5 Y-3", "G4 F0.5", "G91 G1 X1", "G90", "BSPLINE SD=3", "X14 Y2", "X16 Y4", "CSPLINE", "G1",
              "M30", "R1=2 G1 X=R1*3", "G64", "G642 CTOL=0.01", "G9 G1 X3", "N10 G1 X1 Y1 F600", "; comment",
              "(cam comment)", "SOFT FFWON", "G17 G90 G710 G94"]
BAD_LINES = ["G1 X1" + "0" * 400, "G2 X20 Y0 CR=5", "G2 X0.0000001 Y0 CR=0.00000005", "G1 X500", "G1 Y-1e5",
             "X=1/0", "G123", "LBL1:", "GOTOB LBL1", "WHILE 1", "ENDWHILE", "R1=R1+1", "G1 X=R1", "IF R1<3 GOTOB LBL1",
             "G2 X0 Y0 I5 J0", "X[#1*2]", "#1=[#1+1]", "GOTO 10", "N10 X2", "M99", "M98 P100", "O100",
             "G1 X1 F-5", "F0", "G1 X\x00", "\x1b[31m", "CR=1e300", "X1e9", "G1 X999999999 F1", "X-" + "9" * 20]
MARKUP = ["[red]x", ":b:", "a:b:c", "[/]", "[bold]", "\x1b[2J", "ü", ""]
NUMBERS = ["nan", "inf", "-inf", "-1", "0", "1e12", "1e-12", "0.025", "3", "abc", "1,2", "", "0x10"]


@st.composite
def program_text(draw) -> bytes:
    kind = draw(st.sampled_from(["good"] * 6 + ["mixed"] * 4 + ["binary", "utf16", "empty"]))
    if kind == "binary":
        return draw(st.binary(min_size=1, max_size=300))
    if kind == "empty":
        return b""
    pool = GOOD_LINES if kind == "good" else GOOD_LINES + BAD_LINES
    lines = ["G1 X1 Y1 F2000"] + draw(st.lists(st.sampled_from(pool), min_size=1, max_size=12))
    text = "\n".join(lines) + "\n"
    return text.encode("utf-16") if kind == "utf16" else text.encode("utf-8", "surrogateescape")


def _value(draw, good: list[str]) -> str:
    """Mostly a good value, one time in four a bad one (a number or a markup text)."""
    if draw(st.integers(0, 3)):
        return draw(st.sampled_from(good))
    return draw(st.sampled_from(NUMBERS + MARKUP))


@st.composite
def command(draw):
    """(argv, expects files) with the file paths relative to the example's folder (``@`` prefix)."""
    name = draw(st.sampled_from(["check"] * 5 + ["path"] * 3 + ["simulate"] * 5 + ["compare"] * 2 + ["sweep"] * 2
                                + ["compensate", "testpiece", "machine", "version"]))
    out = draw(st.sampled_from(["@out"] * 4 + ["@out/deep/er", "/proc/vcnc-fuzz", "@prog.mpf/sub"]))
    argv: list[str]
    if name == "version":
        return draw(st.sampled_from([["--version"], ["--help"], ["nosuch"], [], ["simulate", "--help"]]))
    if name == "machine":
        return draw(st.sampled_from([["machine", "show", "kx10"], ["machine", "check", "@machine.toml"],
                                     ["machine", "show", "nosuch"], ["machine", "show", "kx10", "--set",
                                                                     "controller.lookahead_blocks=nan"]]))
    if name == "testpiece":
        if draw(st.integers(0, 3)) == 0:
            return ["testpiece", "--mode", "linear", "-o", out]  # a real run (a few seconds)
        return ["testpiece", draw(st.sampled_from(["--tolerance", "--feed", "--mode"])), _value(draw, ["2", "linear"]),
                "-o", out]
    argv = [name]
    if name == "compare":
        argv += ["@prog.mpf", draw(st.sampled_from(["@prog.mpf", "@other.mpf", "@nosuch.mpf"])), "--workers", "1"]
    elif name == "sweep":
        argv += ["@prog.mpf", "--workers", "1", "--param", draw(st.sampled_from(
            ["controller.lookahead_blocks=5,10", "controller.lookahead_blocks=1:2:3", "k=a:b:c",
             "controller.ipo_cycle_s=0.002,0.01", "compensation.tolerance=0.01", "axes.x.max_mm=nan,5"]))]
    else:
        argv.append(draw(st.sampled_from(["@prog.mpf"] * 6 + ["@nosuch.mpf", "@dir", "@binary.nc"])))
    options = {
        "check": [("--dialect", ["sinumerik", "fanuc", "linuxcnc", "klingon"]), ("--loop-limit", ["0", "10", "-1"]),
                  ("--set", ["axes.x.max_mm=5", "axes.x.max_mm=nan", "controller.nosuch=1"]), ("--all-warnings", None)],
        "path": [("--step-mm", ["0.5", "0", "nan"]), ("--export", ["@out/p.csv", "/proc/x.csv", "@dir"]),
                 ("--plot", ["@out/p.png", "@out/p.jpgx", "/proc/x.png", "@out/p.svg"]), ("--error", None)],
        "simulate": [("--out", [out]), ("--trace", None), ("--plot", None), ("--reference", None),
                     ("--start", ["nan,0,0", "inf,0,0", "1,2,3", "1e10,0,0", "0,0"]), ("--strict", None),
                     ("--allow-travel", None), ("--set", ["controller.lookahead_blocks=5", "axes.x.max_mm=inf",
                                                          "controller.ipo_cycle_s=0"]),
                     ("--loop-limit", ["0", "5", "100"]), ("--dialect", ["fanuc", "bad"])],
        "compare": [("--out", [out]), ("--reference", ["@ref.csv", "@prog.mpf", "@nosuch.csv", "@empty.csv"]),
                    ("--report", None), ("--set", ["axes.x.max_mm=5", "controller.lookahead_blocks=0"])],
        "sweep": [("--out", [out]), ("--target-error", ["0.02", "nan", "-1"]), ("--samples", ["1", "0", "-2"]),
                  ("--set", ["axes.x.max_mm=5", "drives.x.feedforward=maybe"]), ("--fresh", None)],
        "compensate": [("--tolerance", ["0.01", "nan", "inf", "0", "-1", "1e9"]),
                       ("-o", ["@out/c.mpf", "/proc/c.mpf", "@prog.mpf", "@dir"])],
    }[name]
    for flag, values in draw(st.lists(st.sampled_from(options), max_size=4, unique_by=lambda o: o[0])):
        argv.append(flag)
        if values is not None:
            argv.append(_value(draw, values))
    return argv


FILES = {
    "other.mpf": b"G1 X10 Y5 F3000\nG2 X20 Y5 CR=5\nM30\n",
    "ref.csv": b"x_mm,y_mm,z_mm\n0,0,0\n10,5,0\n20,5,0\n",
    "empty.csv": b"",
    "binary.nc": bytes(range(256)),
    "machine.toml": b"name = 'x'\n[controller]\nipo_cycle_s = nan\n",
}


def _made(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")}


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(program=program_text(), argv=command())
def test_any_command_line_ends_with_a_documented_exit_code_and_no_half_written_file(program, argv):
    folder = Path(tempfile.mkdtemp(prefix="vcnc-fuzz-"))
    cwd = os.getcwd()
    try:
        (folder / "prog.mpf").write_bytes(program)
        (folder / "dir").mkdir()
        for name, data in FILES.items():
            (folder / name).write_bytes(data)
        before = _made(folder)
        args = [str(folder / a[1:]) if a.startswith("@") else a for a in argv]
        stdout, stderr = io.StringIO(), io.StringIO()
        os.chdir(folder)
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            code = main(args)
        output = stdout.getvalue() + stderr.getvalue()
        event(f"{' '.join(argv[:1]) or '(none)'} -> exit {code}")
        assert "Traceback" not in output, output[-3000:]
        documented_1 = "--strict" in args or args[:1] == ["sweep"]
        assert code in (0, 2, 3, 130) or (code == 1 and documented_1), (code, output[-3000:])
        made = _made(folder) - before
        assert not [m for m in made if Path(m).name.startswith(".") and m.endswith(".tmp")], made
        if code in (2, 3) and "no point could be simulated" not in output:
            assert not [m for m in made if (folder / m).is_file()], (code, sorted(made), output[-2000:])
    finally:
        os.chdir(cwd)
        shutil.rmtree(folder, ignore_errors=True)
