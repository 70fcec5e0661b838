"""Set-points: the plan sampled every IPO cycle, dwells held, any chunking gives the same rows."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from controller.ipo.setpoints import Dwell, SetpointStream, concatenate, dwells, interpolate, path_position
from controller.nc import read_program
from controller.path import PathSettings, build_path
from controller.planner import PlannerLimits, path_samples, plan_feed
from machine_models import load_machine

T = 0.001
PROGRAM = """G1 X20 Y10 F3000
G2 X40 Y10 CR=10
G4 F0.05
G1 X60 Y0
M30
"""


def _plan_and_path():
    mach = load_machine("kx10")
    prog = read_program("t.mpf", text=PROGRAM, dialect="sinumerik")
    path = build_path(prog.blocks, PathSettings.from_machine(mach))
    samples = path_samples(path, mach)
    return path, plan_feed(samples, PlannerLimits.from_machine(mach))


def test_dwell_rows_hold_the_exact_point_and_add_their_cycles():
    path, plan = _plan_and_path()
    dwell = next(e for e in path.events if e.kind == "dwell")
    plain = SetpointStream(plan, path_position(path), T)
    stream = SetpointStream(plan, path_position(path), T, [Dwell(dwell.s_mm, 50)])
    assert stream.n_rows == plain.n_rows + 50 and stream.dwell_total_s == pytest.approx(0.05)
    traj = concatenate(c.rows for c in stream)
    held = np.flatnonzero((traj.feed_mm_s == 0) & (np.abs(traj.s_mm - dwell.s_mm) < 1e-12))
    assert held.size >= 50
    np.testing.assert_allclose(traj.pos_mm[held], np.repeat(path.evaluate([dwell.s_mm], 0)[0], held.size, 0),
                               atol=1e-12)
    assert np.all(np.diff(traj.s_mm) >= 0) and np.allclose(np.diff(traj.t_s), T)
    # the rows before and after the hold are the plan's own rows
    first = held[0] if traj.s_mm[held[0] - 1] < dwell.s_mm - 1e-9 else held[1]
    ref = concatenate(c.rows for c in plain)
    np.testing.assert_array_equal(traj.pos_mm[:first - 1], ref.pos_mm[:first - 1])
    np.testing.assert_array_equal(traj.pos_mm[-100:], ref.pos_mm[-100:])


def test_dwells_of_the_path_events_in_whole_cycles():
    events = [SimpleNamespace(kind="dwell", s_mm=5.0, dwell_s=0.0504), SimpleNamespace(kind="stop", s_mm=7.0, dwell_s=0),
              SimpleNamespace(kind="dwell", s_mm=9.0, dwell_s=0.0)]
    assert dwells(events, 0.002) == [Dwell(5.0, 25)]
    path, _ = _plan_and_path()
    holds = dwells(path.events, T)
    (g4,) = [d for d in holds if d.category == "dwell"]
    assert g4.cycles == 50 and g4.s_mm == pytest.approx(np.hypot(20, 10) + np.pi * 10)  # at the arc's end
    # program start and end (M30) are holds too, at the path's ends, "other"
    mach = load_machine("kx10", ["cycle.program_start_s=0.5", "cycle.program_end_s=1.5"])
    prog = read_program("t.mpf", text=PROGRAM, dialect="sinumerik")
    events = build_path(prog.blocks, PathSettings.from_machine(mach)).events
    assert [(d.s_mm, d.cycles, d.category) for d in dwells(events, T) if d.category != "dwell"] == [
        (0.0, 500, "other"), (path.length_mm, 1500, "other")]
    assert [d for d in holds if d.category != "dwell"] == []  # kx10 counts neither
    # the program start is before the first line (line 0, as MTConnect logs count it), M30 on its own
    assert [d.line for d in dwells(events, T) if d.category != "dwell"] == [0, PROGRAM.splitlines().index("M30") + 1]


def test_holds_on_one_row_keep_their_order_and_categories():
    path, plan = _plan_and_path()
    s = float(path.block_s_mm[2])
    holds = [Dwell(s, 7, "tool_change"), Dwell(s, 5, "spindle"), Dwell(0.0, 3, "other")]
    stream = SetpointStream(plan, path_position(path), T, holds)
    assert [d.category for d in stream.holds] == ["other", "tool_change", "spindle"]
    held = stream.held_rows(0, stream.n_rows)
    assert [int(np.count_nonzero(held == k)) for k in range(3)] == [3, 7, 5]
    # the held rows of one row's holds follow each other, tool change first
    at = np.flatnonzero(held >= 1)
    assert np.all(np.diff(at) == 1) and list(held[at]) == [1] * 7 + [2] * 5
    # the plan rows around them are the plain stream's
    plain = concatenate(c.rows for c in SetpointStream(plan, path_position(path), T))
    rows = concatenate(c.rows for c in stream)
    np.testing.assert_array_equal(rows.pos_mm[held < 0], plain.pos_mm)


def test_first_plan_row_at_or_after_is_the_bisection_of_the_rows():
    path, plan = _plan_and_path()
    stream = SetpointStream(plan, path_position(path), T)
    rows = concatenate(c.rows for c in stream)
    targets = np.array([0.0, 1e-9, 3.0, float(path.block_s_mm[1]), float(path.block_s_mm[3]), plan.length_mm,
                        plan.length_mm + 1.0])
    got = stream.first_plan_row_at_or_after(targets[::-1])[::-1]
    expected = [int(np.searchsorted(rows.s_mm, x, side="left")) for x in targets]
    assert list(got) == expected


def test_chunks_of_any_size_are_the_whole_run_and_start_at_rest():
    path, plan = _plan_and_path()
    whole = interpolate(plan, path_position(path), T, [Dwell(path.block_s_mm[2], 50)])
    stream = SetpointStream(plan, path_position(path), T, [Dwell(path.block_s_mm[2], 50)])
    for size in (1000, 4096, 1 << 20):
        chunks = list(stream.chunks(size))
        np.testing.assert_array_equal(concatenate(c.rows for c in chunks).pos_mm, whole.pos_mm)
        np.testing.assert_array_equal(chunks[0].before_mm, np.repeat(whole.pos_mm[:1], 3, axis=0))
        for c in chunks:  # each chunk's finite differences equal the whole run's
            v, a, j = c.derivatives_t()
            lo, hi = c.start, c.start + c.rows.t_s.size
            np.testing.assert_allclose(j.T, whole.derivative(3, lo, hi), rtol=1e-9, atol=1e-4)
            np.testing.assert_allclose(v.T, whole.derivative(1, lo, hi), rtol=1e-12, atol=1e-12)
    assert whole.feed_mm_s[-1] == 0.0 and whole.s_mm[-1] == plan.length_mm
    np.testing.assert_allclose(whole.pos_mm[-1], [60.0, 0.0, 0.0], atol=1e-9)


def test_path_position_is_the_path_evaluation():
    path, _ = _plan_and_path()
    s = np.linspace(0.0, path.length_mm, 777)
    np.testing.assert_array_equal(path_position(path)(s), path.evaluate(s, 0)[0])


def test_held_rows_carry_the_line_of_their_hold():
    path, plan = _plan_and_path()
    holds = dwells(path.events, T)
    (g4,) = [d for d in holds if d.category == "dwell"]
    assert g4.line == 3  # the G4 F0.05 line
    stream = SetpointStream(plan, path_position(path), T, holds)
    rows = concatenate(c.rows for c in stream)
    held = stream.held_rows(0, stream.n_rows)
    assert set(rows.line[held >= 0].tolist()) == {3}
    plain = concatenate(c.rows for c in SetpointStream(plan, path_position(path), T))
    np.testing.assert_array_equal(rows.line[held < 0], plain.line)  # the moving rows keep theirs
    # a hold without a line takes the line of the block at its s (the block after the arc: line 4)
    anon = SetpointStream(plan, path_position(path), T, [Dwell(g4.s_mm, 5)])
    anon_rows = concatenate(c.rows for c in anon)
    assert set(anon_rows.line[anon.held_rows(0, anon.n_rows) >= 0].tolist()) == {4}
