"""``vcnc simulate``: metrics, trace and plots; exit codes 1 (--strict), 2 and 3."""

from __future__ import annotations

import json
import math

import pytest

import numpy as np

from controller.cli.app import main
import dataclasses
import controller.simulate as sim
from controller.ipo.limits import KNEE_RULE, TRANSITION_RULE, LimitReport, LimitViolation
from controller.ipo.limits import RULES
from machine_models import load_machine
import io
from rich.console import Console
from controller.cli.simulate import print_summary
from controller.simulate import simulate


def test_cli_writes_metrics_trace_and_plots(tmp_path, capsys):
    prog = tmp_path / "p.mpf"
    prog.write_text("G1 X10 Y5 F3000\nG2 X20 Y5 CR=5\nM30\n")
    out = tmp_path / "out"
    assert main(["simulate", str(prog), "-m", "kx10", "--out", str(out), "--trace", "--plot"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["cycle_time_s"] > 0 and metrics["program"] == str(prog)
    lines = (out / "trace.csv").read_text().splitlines()
    assert lines[0] == "t_s,x_mm,y_mm,z_mm,feed_mm_s,line,x_act_mm,y_act_mm,z_act_mm"
    assert len(lines) - 1 == metrics["ipo_cycles"]  # every IPO cycle, written while it ran
    last = [float(v) for v in lines[-1].split(",")]
    assert last[0] == pytest.approx(metrics["cycle_time_s"]) and last[1:4] == pytest.approx([20, 5, 0])
    assert (out / "feed.png").stat().st_size > 1000 and (out / "contour.png").stat().st_size > 1000
    assert not list(out.glob(".*.tmp"))
    assert "cycle time" in capsys.readouterr().out


def test_a_failing_run_with_trace_leaves_no_trace_file(tmp_path):
    prog = tmp_path / "p.mpf"
    prog.write_text("G1 X10 F3000\nG2 X5 CR=1\nM30\n")  # the arc cannot close: a path error
    out = tmp_path / "out"
    assert main(["simulate", str(prog), "--out", str(out), "--trace"]) == 2
    assert not list(out.glob("*")) and not list(out.glob(".*"))


def test_cli_bad_program_exit_2_and_unwritable_output_exit_3(tmp_path, capsys):
    bad = tmp_path / "bad.mpf"
    bad.write_text("G1 X10 F100\nG2 X5\n")
    assert main(["simulate", str(bad)]) == 2
    assert "bad.mpf:2:1: error" in capsys.readouterr().err
    good = tmp_path / "good.mpf"
    good.write_text("G1 X10 F3000\n")
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    assert main(["simulate", str(good), "--out", str(blocker / "sub")]) == 3
    assert main(["simulate", str(good), "--set", "controller.lookahead_blocks=0"]) == 2


def _with_limits(monkeypatch, report):
    """``simulate`` as it is, its limit report replaced by ``report``."""


    real = sim.simulate

    def replaced(*args, **kwargs):
        result = real(*args, **kwargs)
        return dataclasses.replace(result, report=dataclasses.replace(result.report, limits=report))

    monkeypatch.setattr(sim, "simulate", replaced)


def test_strict_exits_1_on_a_violation_or_an_exemption_not_allowed(tmp_path, monkeypatch, capsys):

    prog = tmp_path / "p.mpf"
    prog.write_text("G1 X10 F3000\nM30\n")
    exempt = ((KNEE_RULE, 3), (TRANSITION_RULE, 0))
    _with_limits(monkeypatch, LimitReport(exemptions=exempt))
    assert main(["simulate", str(prog)]) == 0
    assert "knee_MD32310 3 cycles" in capsys.readouterr().out
    assert main(["simulate", str(prog), "--strict"]) == 1
    assert main(["simulate", str(prog), "--strict", "--allow", KNEE_RULE]) == 0  # (the other rule counted 0)
    violation = (LimitViolation("x", "jerk", 2.0, 1.0, 3, 0.1, 1, TRANSITION_RULE),)
    _with_limits(monkeypatch, LimitReport(violation, 3, exempt))
    assert main(["simulate", str(prog), "--strict", "--allow", KNEE_RULE, "--allow", TRANSITION_RULE]) == 1
    out = capsys.readouterr().out
    assert "3 cycles (no machine rule allows them)" in out and "allowance of transition_jerk_MD32432" in out


def test_allow_names_an_unknown_rule_exit_2_with_the_valid_ones(tmp_path, capsys):

    prog = tmp_path / "p.mpf"
    prog.write_text("G1 X10 F3000\nM30\n")
    assert main(["simulate", str(prog), "--strict", "--allow", "knee"]) == 2
    err = capsys.readouterr().err
    assert "'knee'" in err and all(rule in err for rule in RULES)


SQUARE = "G1 X20 F3000\nY20\nX0\nY0\nM30\n"
# the knee rule with f = 2.4 (the velocity jump at a 90° knee is 2.4·a_max·T: one of its two
# cycles at least is above a_max) and a transition jerk the knee jerk stays within
RULES_ONLY = ["--set", "controller.max_accel_ovl_factor=2.4"] + [
    arg for a in "xyz" for arg in ("--set", f"axes.{a}.transition_jerk_mm_s3=1e12")]


def test_strict_on_a_real_run_fails_on_exemptions_until_their_rules_are_allowed(tmp_path):
    prog = tmp_path / "sq.mpf"
    prog.write_text(SQUARE)
    out = tmp_path / "out"
    assert main(["simulate", str(prog), "--out", str(out), *RULES_ONLY]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["limit_violations"] == 0
    assert metrics["limit_exemptions"]["knee_MD32310"] >= 3 and metrics["limit_exemptions"]["transition_jerk_MD32432"]
    assert main(["simulate", str(prog), "--strict", *RULES_ONLY]) == 1
    assert main(["simulate", str(prog), "--strict", "--allow", "knee_MD32310", *RULES_ONLY]) == 1
    assert main(["simulate", str(prog), "--strict", "--allow", "knee_MD32310",
                 "--allow", "transition_jerk_MD32432", *RULES_ONLY]) == 0


def _trace_use(path, cycle_s: float, limits: dict[str, float]) -> dict[str, tuple[float, int, int]]:
    """From a trace CSV: per quantity, the largest |backward difference| / axis limit over every
    row and axis (at rest before the first row), and its row and axis."""
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    x = np.vstack([np.repeat(data[:1, 1:4], 3, axis=0), data[:, 1:4]])
    out = {}
    for order, q in ((1, "velocity"), (2, "acceleration"), (3, "jerk")):
        d = np.abs(np.diff(x, n=order, axis=0)[-len(data):]) / cycle_s**order / limits[q]
        row, axis = np.unravel_index(np.argmax(d), d.shape)
        out[q] = (float(d.max()), int(row), int(axis))
    return out


@pytest.mark.parametrize("ipo_s", [0.002, 0.001])
def test_axis_limit_use_equals_the_finite_differences_of_the_trace_on_a_dense_polyline(tmp_path, ipo_s):
    """A dense G1 polyline in G64 SOFT (400 blocks of 0.17 mm around a circle of R 5 mm, twice):
    every joint is a knee, the knee rule lets the feed through, and the set-points' jerk there is
    what ``axis_limit_use`` says: the trace's own finite differences, within 1 %."""
    n, radius = 400, 5.0
    step = 0.17 / radius
    pts = [(radius * np.cos(k * step) - radius, radius * np.sin(k * step)) for k in range(1, n + 1)]
    prog = tmp_path / "poly.mpf"
    prog.write_text("SOFT G64 G1 F4800\n" + "".join(f"X{x:.4f} Y{y:.4f}\n" for x, y in pts) + "M30\n")
    out = tmp_path / "out"
    assert main(["simulate", str(prog), "--out", str(out), "--trace", "--set", f"controller.ipo_cycle_s={ipo_s}"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["ipo_cycle_s"] == ipo_s

    ax = load_machine("kx10").axes.x  # every axis has the same limits on kx10
    limits = {"velocity": ax.max_velocity_mm_s, "acceleration": ax.max_accel_mm_s2, "jerk": ax.max_jerk_mm_s3}
    trace = _trace_use(out / "trace.csv", metrics["ipo_cycle_s"], limits)
    for q in ("velocity", "acceleration", "jerk"):
        assert metrics["axis_limit_use"][q] == pytest.approx(trace[q][0], rel=0.01), q
    assert metrics["axis_limit_use"]["jerk"] > 1.0  # the knee jerk is reported, not hidden
    ratio, row, axis = trace["jerk"]
    at = metrics["axis_limit_use_at"]["jerk"]
    assert at["axis"] == "xyz"[axis] and at["t_s"] == pytest.approx(row * metrics["ipo_cycle_s"], abs=1e-9)
    # every cycle above 1.005·limit is counted: as a violation or as an exemption by its rule (a
    # cycle exempt on one axis and violating on another counts in both)
    # (cycles within the trace's rounding of 1.005·limit can fall either way: bracket them)
    certainly = _trace_cycles_over(out / "trace.csv", metrics["ipo_cycle_s"], limits, side=+1)
    possibly = _trace_cycles_over(out / "trace.csv", metrics["ipo_cycle_s"], limits, side=-1)
    counts = [metrics["limit_violations"], *metrics["limit_exemptions"].values()]
    assert certainly > 0 and max(counts) <= possibly and certainly <= sum(counts)
    assert set(metrics["limit_exemptions"]) == {"knee_MD32310", "transition_jerk_MD32432"}


#: The trace writes positions to 1e-6 mm: a backward difference of order n read from it is off by
#: at most 2**n · 0.5e-6 mm / T**n (the binomial weights sum to 2**n).
TRACE_ROUNDING_MM = 0.5e-6


def _trace_cycles_over(path, cycle_s: float, limits: dict[str, float], side: int = 0) -> int:
    """Rows of a trace CSV where any axis' backward difference exceeds 1.005 × its limit; with
    ``side`` = +1 (−1) the rows that exceed it even when the trace's rounding is taken against (for)
    them: ``side=+1`` rows certainly exceed it, ``side=-1`` rows possibly do."""
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    x = np.vstack([np.repeat(data[:1, 1:4], 3, axis=0), data[:, 1:4]])
    over = np.zeros(len(data), bool)
    for order, q in ((1, "velocity"), (2, "acceleration"), (3, "jerk")):
        d = np.abs(np.diff(x, n=order, axis=0)[-len(data):]) / cycle_s**order
        rounding = 2**order * TRACE_ROUNDING_MM / cycle_s**order
        over |= (d - side * rounding > 1.005 * limits[q]).any(axis=1)
    return int(np.count_nonzero(over))


@pytest.mark.parametrize("start", ["nan,0,0", "inf,0,0", "0,-inf,0", "1e10,0,0", "1,2", "a,b,c"])
def test_a_bad_start_position_is_exit_2(tmp_path, capsys, start):
    prog = tmp_path / "p.mpf"
    prog.write_text("G1 X10 F3000\n")
    assert main(["simulate", str(prog), "--start", start]) == 2
    err = capsys.readouterr().err
    assert f"--start '{start}': expected three finite numbers" in err and "Traceback" not in err


def test_a_full_circle_as_the_only_motion_is_simulated(tmp_path, capsys):
    prog = tmp_path / "c.mpf"
    prog.write_text("G1 F1000\nG2 X0 Y0 I5 J0\n")
    out = tmp_path / "o"
    assert main(["simulate", str(prog), "-o", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["path_length_mm"] == pytest.approx(2 * math.pi * 5, rel=1e-12)
    assert metrics["cycle_time_s"] > metrics["nominal_time_s"] == pytest.approx(2 * math.pi * 5 / (1000 / 60))


def test_a_motion_too_short_to_measure_is_exit_2(tmp_path, capsys):
    prog = tmp_path / "a.mpf"
    prog.write_text("G1 X0 Y0 F1000\nG2 X0.0000001 Y0 CR=0.00000005\n")
    assert main(["simulate", str(prog)]) == 2
    err = capsys.readouterr().err
    assert "a.mpf: the program moves 1.57e-07 mm in 2 IPO cycles: too short to measure" in err


def test_a_path_outside_the_travel_is_an_error_or_with_allow_travel_a_violation(tmp_path, capsys):
    prog = tmp_path / "far.mpf"
    prog.write_text("G1 X100 F6000\nG1 X500\nG1 X0\n")  # kx10: X from -400 to 400 mm
    assert main(["simulate", str(prog)]) == 2
    err = capsys.readouterr().err
    assert f"{prog}:2:1: error: the path reaches X 500 mm, above the software limit max_mm = 400 mm" in err
    assert "--allow-travel" in err and "Traceback" not in err
    out = tmp_path / "o"
    assert main(["simulate", str(prog), "--allow-travel", "-o", str(out)]) == 0
    (v,) = json.loads((out / "metrics.json").read_text())["violations"]
    assert (v["axis"], v["quantity"], v["value"], v["limit"], v["line"]) == ("x", "position", 500.0, 400.0, 2)
    assert v["cycles"] > 0 and v["t_s"] > 0
    assert "axis x position 500 beyond the software limit 400" in capsys.readouterr().out
    assert main(["simulate", str(prog), "--allow-travel", "--strict"]) == 1
    assert main(["simulate", str(prog), "--set", "axes.x.max_mm=600"]) == 0


def test_an_unwritable_out_is_exit_3_before_any_work(tmp_path, monkeypatch, capsys):

    monkeypatch.setattr(sim, "simulate", lambda *a, **k: pytest.fail("simulated before the output was checked"))
    prog = tmp_path / "p.mpf"
    prog.write_text("G1 X10 F3000\n")
    assert main(["simulate", str(prog), "--out", "/proc/vcnc-out", "--trace"]) == 3
    assert "cannot write the results there" in capsys.readouterr().err


def test_a_huge_number_is_a_located_error_not_inf(tmp_path, capsys):
    prog = tmp_path / "big.mpf"
    prog.write_text("G1 X1" + "0" * 5_000_000 + " F1000\n")
    assert main(["simulate", str(prog)]) == 2
    err = capsys.readouterr().err
    assert f"{prog}:1:4: error: number 100000000000...000000 (5000001 characters) is out of range" in err
    assert len(err) < 1000


def test_optional_stop_switch_makes_m1_stop(tmp_path, capsys):
    prog = tmp_path / "p.nc"
    prog.write_text("G21 G1 X10 F3000\nM1\nG1 X20\nM30\n")
    runs = {}
    for name, extra in (("off", []), ("on", ["--optional-stop"])):
        out = tmp_path / name
        assert main(["simulate", str(prog), "--out", str(out), "--set", "cycle.program_stop_s=3", *extra]) == 0
        runs[name] = json.loads((out / "metrics.json").read_text())
    assert runs["off"]["cycle_time_by_category_s"]["other"] == 0.0
    assert runs["on"]["cycle_time_by_category_s"]["other"] == pytest.approx(3.0)
    assert runs["on"]["cycle_time_s"] > runs["off"]["cycle_time_s"] + 3.0  # and the path stops at M1
    assert "by category" in capsys.readouterr().out


def test_the_summary_shows_a_long_program_name_whole_at_80_columns(tmp_path):



    prog = tmp_path / ("finishing_pass_customer_part_4711_revision_B_" + "x" * 40 + ".mpf")
    prog.write_text("G1 X10 F3000\nG1 Y10\n")
    console = Console(width=80, record=True, file=io.StringIO())
    print_summary(simulate(prog), console)
    text = console.export_text()
    assert max(len(line) for line in text.splitlines()) <= 80 and "…" not in text
    lines = text.splitlines()
    start = len(lines[0]) - len(lines[0][len("program"):].lstrip())  # where the value column starts
    assert str(prog) in "".join(line[start:].rstrip() for line in lines[:4])  # folded, not cut
