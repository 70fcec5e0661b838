"""``vcnc simulate --blocks FILE``: the time per NC line, checked against the trace it came from,
the lengths of the program, the cycle time and the slowest zones."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import controller.simulate as simulate_module
from controller.cli.app import main
from controller.cli.blocks import COLUMNS, BlockTimes, block_rows
from controller.planner import DEFAULT_STEP_MM
from controller.simulate import simulate
from controller.units import S_PER_MIN

REPO = Path(__file__).resolve().parents[2]


def _table(path: Path) -> dict[int, dict]:
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows and tuple(rows[0]) == COLUMNS
    return {int(r["line"]): r for r in rows}


def _run(program: Path):
    times = BlockTimes()
    result = simulate(program, "kx10", start_mm=(0.0, 0.0, 0.0), on_chunk=times)
    return result, {r["line"]: r for r in block_rows(result, times)}


def test_lines_start_one_after_the_other_at_their_lengths_and_feeds(tmp_path):
    prog = tmp_path / "three.mpf"
    prog.write_text("G1 X50 F3000\nG1 X100 F6000\nG1 X110 F3000\nM30\n")
    result, rows = _run(prog)
    one, two = rows[1], rows[2]
    assert one["start_s"] == 0.0 and two["start_s"] == pytest.approx(one["duration_s"], abs=2e-6)  # (6 digits)
    assert sum(r["length_mm"] for r in rows.values()) == pytest.approx(result.path.length_mm, abs=1e-5)
    for r, programmed in ((one, 50.0), (two, 50.0), (rows[3], 10.0)):  # the plan's line table, see below
        assert abs(r["length_mm"] - programmed) <= DEFAULT_STEP_MM + 1e-9
    assert (one["feed_prog_mm_min"], two["feed_prog_mm_min"]) == (3000.0, 6000.0)
    for r in (one, two):
        assert r["category"] == "feed"
        assert r["feed_mean_mm_min"] == pytest.approx(r["length_mm"] / r["duration_s"] * S_PER_MIN, rel=1e-5)
        assert 0.0 <= r["feed_min_mm_min"] <= r["feed_mean_mm_min"] <= r["feed_prog_mm_min"]
    assert one["feed_min_mm_min"] == 0.0 and one["binding_limit"] == "stop"  # from rest
    assert two["feed_min_mm_min"] > 0.0  # tangent joins: no stop between the lines
    assert rows[3]["start_s"] == pytest.approx(two["start_s"] + two["duration_s"], abs=2e-6)
    assert rows[3]["feed_min_mm_min"] == 0.0
    total = sum(r["duration_s"] for r in rows.values())
    cycle = result.metrics["ipo_cycle_s"]
    assert 0.0 <= result.metrics["cycle_time_s"] - total < cycle + 1e-5


def test_a_dwell_line_holds_its_time_and_does_not_move(tmp_path):
    prog = tmp_path / "dwell.mpf"
    prog.write_text("G1 X20 F3000\nG4 F0.5\nG1 X40\nM30\n")
    result, rows = _run(prog)
    dwell = rows[2]
    assert dwell["category"] == "dwell" and dwell["length_mm"] == 0.0
    assert dwell["duration_s"] == pytest.approx(0.5, abs=result.metrics["ipo_cycle_s"])
    assert dwell["feed_prog_mm_min"] is None and dwell["binding_limit"] is None
    assert rows[1]["start_s"] + rows[1]["duration_s"] <= dwell["start_s"] + 2e-6


@pytest.mark.xfail(strict=True, reason="FeedPlan.line_start_s_mm (planner/plan.py _line_table) starts each line one "
                                       "planner sample before its first point: the trace's line column, LineTimer "
                                       "and this table follow it")
def test_line_boundaries_are_the_programmed_points(tmp_path):
    prog = tmp_path / "dwell.mpf"
    prog.write_text("G1 X50 F3000\nG4 F0.5\nG1 X100\nM30\n")
    _, rows = _run(prog)
    assert rows[1]["length_mm"] == pytest.approx(50.0, abs=1e-9)
    assert rows[3]["start_s"] == pytest.approx(rows[2]["start_s"] + rows[2]["duration_s"], abs=2e-6)


def test_a_loop_sums_its_passes_and_starts_at_the_first(tmp_path):
    prog = tmp_path / "loop.mpf"
    prog.write_text("G1 X0 Y0 F3000\nR1=0\nLBL1:\nG1 X10\nG1 X0\nR1=R1+1\nIF R1<3 GOTOB LBL1\nM30\n")
    result, rows = _run(prog)
    assert rows[4]["length_mm"] + rows[5]["length_mm"] == pytest.approx(60.0, abs=1e-9)  # 3 passes of 10 + 10 mm
    assert abs(rows[4]["length_mm"] - 30.0) <= 3 * DEFAULT_STEP_MM + 1e-9  # (the line table, see above)
    assert rows[4]["start_s"] < rows[5]["start_s"] < rows[4]["start_s"] + rows[4]["duration_s"] + 2e-6
    assert sum(r["duration_s"] for r in rows.values()) == pytest.approx(result.metrics["cycle_time_s"],
                                                                       abs=result.metrics["ipo_cycle_s"])


def test_the_table_agrees_with_the_trace_and_the_slowest_zones(tmp_path, capsys):
    """sample.mpf: each line starts within the IPO cycle before its first trace row; the slowest
    zone's limit is the binding limit of a line inside it; lengths add up to the path."""
    out, blocks = tmp_path / "out", tmp_path / "blocks.csv"
    assert main(["simulate", str(REPO / "programs" / "sample.mpf"), "-o", str(out), "--trace",
                 "--blocks", str(blocks)]) == 0
    assert f"time per NC line written to {blocks}" in capsys.readouterr().out
    table = _table(blocks)
    trace = np.loadtxt(out / "trace.csv", delimiter=",", skiprows=1)
    t, line, cycle = trace[:, 0], trace[:, 5].astype(int), trace[1, 0] - trace[0, 0]
    for k, r in table.items():
        rows_on = np.flatnonzero(line == k)
        if rows_on.size:
            first = t[rows_on[0]]
            assert first - cycle - 1e-6 <= float(r["start_s"]) <= first + 1e-6, (k, r["start_s"], first)
    metrics = json.loads((out / "metrics.json").read_text())
    assert sum(float(r["length_mm"]) for r in table.values()) == pytest.approx(metrics["path_length_mm"], abs=1e-4)
    zone = metrics["slowest_zones"][0]
    name = zone["binding_limit"] + (f" ({zone['axis']})" if zone["axis"] else "")
    lo, hi = zone["lines"]
    assert any(r["binding_limit"] == name for k, r in table.items() if lo <= k <= hi), (zone, name)


def test_an_unwritable_blocks_file_is_exit_3_before_any_work(tmp_path, monkeypatch, capsys):
    prog = tmp_path / "p.mpf"
    prog.write_text("G1 X10 F3000\n")
    monkeypatch.setattr(simulate_module, "simulate", lambda *a, **k: pytest.fail("started the simulation"))
    assert main(["simulate", str(prog), "--blocks", "/proc/vcnc/blocks.csv"]) == 3
    assert "cannot write the block table there" in capsys.readouterr().err
    assert main(["simulate", str(prog), "--blocks", str(tmp_path)]) == 3
    assert "is a folder" in capsys.readouterr().err


def test_a_tool_change_first_starts_the_first_move_after_it(tmp_path):
    """Row 0 (at rest, t = 0) stands one cycle for the first motion line before the M6 hold's
    rows: the move starts after the tool change, not at 0."""
    prog = tmp_path / "m6.mpf"
    prog.write_text("T1 M6\nG0 X10\nG1 X20 F3000\nM30\n")
    result, rows = _run(prog)
    change, rapid = rows[1], rows[2]
    assert change["category"] == "tool_change"
    assert change["duration_s"] == pytest.approx(result.machine.cycle.tool_change_s, abs=result.metrics["ipo_cycle_s"])
    assert rapid["start_s"] == pytest.approx(change["start_s"] + change["duration_s"], abs=2e-6)
