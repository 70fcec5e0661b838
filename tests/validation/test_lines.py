"""Line categories of a program, and the predicted seconds per NC line from the set-point rows."""

from __future__ import annotations

import numpy as np
import pytest

from controller.nc import read_program
from controller.simulate import simulate
from controller.validation.lines import CATEGORIES, LineTimer, file_lines, line_categories
from machine_models import load_machine

ISO = """%
O0001(T3 M6 IN A COMMENT)
G20
G0G17G90
T3M6
G0X1.Y1.S12000M3
Z1.M8
G1Z-.1F30.
X2.
G4P500
G0Z1.
G91G28Z0.M9
M01
T4 M06 ; second tool
G0X0Y0
S8000
G0X1.
G1X2.F20. S9000
G1X3.
M30
%
"""


def test_categories_of_a_hand_made_program(tmp_path):
    path = tmp_path / "p.nc"
    path.write_text(ISO)
    lines = file_lines(path)
    cats = line_categories(read_program(path), lines)
    assert cats.n_lines == len(lines) == 21
    names = cats.names()
    expected = {0: "other", 1: "other", 2: "other", 3: "other", 4: "other", 5: "tool_change", 6: "rapid",
                7: "spindle", 8: "spindle", 9: "feed", 10: "dwell", 11: "rapid", 12: "rapid", 13: "other",
                14: "tool_change", 15: "rapid", 16: "other", 17: "spindle", 18: "spindle", 19: "feed", 20: "other",
                21: "other"}
    assert {k: names[k] for k in expected} == expected
    split = cats.split(np.arange(22, dtype=float))
    assert set(split) == set(CATEGORIES) and sum(split.values()) == pytest.approx(sum(range(22)))
    assert split["tool_change"] == 5 + 14 and split["dwell"] == 10


def test_line_times_sum_to_the_cycle_time_and_split_cycles_at_the_plan_boundaries(tmp_path):
    path = tmp_path / "p.mpf"
    path.write_text("G1 X10 F600\nX20\nX20.3\nX30\nG4 F0.5\nG1 X40\nM30\n")
    machine = load_machine("kx10")
    timer = LineTimer()
    result = simulate(path, machine, on_chunk=timer)
    sec = timer.seconds(result.plan, 7)
    assert sec.shape == (8,) and np.all(sec >= 0)
    # the cycle time is the first IPO cycle at or after the plan's end; the line times stop at the end
    cycle = result.metrics["cycle_time_s"]
    assert sec.sum() == pytest.approx(result.plan.duration_s + 0.5, abs=1e-9)  # + the 0.5 s dwell
    assert 0 <= cycle - sec.sum() < machine.ipo_cycle_s
    # independent: the time at which the plan reaches each line-table boundary, by bisection on s(t)
    plan = result.plan

    def t_at(s_mm):
        lo, hi = 0.0, plan.duration_s
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if plan.sample(np.array([mid]))[0][0] < s_mm else (lo, mid)
        return hi

    starts, lines = plan.line_start_s_mm, plan.line_no
    # lines 1-3 run before the dwell: their times are the plan's times between boundaries (to a
    # fraction of a cycle: the split is linear in s within a cycle)
    t = [0.0] + [t_at(s) for s in starts[1:]]
    for k in range(len(lines) - 1):
        if lines[k] in (1, 2, 3):
            assert sec[lines[k]] == pytest.approx(t[k + 1] - t[k], abs=2e-5)


def test_line_times_do_not_depend_on_the_chunks(tmp_path):
    path = tmp_path / "p.mpf"
    path.write_text("G1 X10 F3000\nG1 X10.05\nG1 X10.1 Y0.02\nG2 X20 Y0 CR=6\nG1 X0\nM30\n")
    machine = load_machine("kx10")
    whole = LineTimer()
    result = simulate(path, machine, on_chunk=whole)
    traj = result.trajectory
    for size in (1, 7, 1000):
        parts = LineTimer()
        for chunk in traj.chunks(size):
            parts(chunk.rows)
        assert parts.seconds(result.plan, 6) == pytest.approx(whole.seconds(result.plan, 6), abs=1e-12)


def test_line_times_are_continuous_in_the_feed(tmp_path):
    """A change of the feed far below one IPO cycle's worth of time moves the line times by that much,
    not by whole cycles (a fit by finite differences needs it)."""
    machine = load_machine("kx10")
    secs = []
    for feed in (600.0, 600.06):
        path = tmp_path / f"p{feed}.mpf"
        path.write_text(f"G1 X10 F{feed}\nX20\nX30\nM30\n")
        timer = LineTimer()
        result = simulate(path, machine, on_chunk=timer)
        secs.append(timer.seconds(result.plan, 4))
    change = secs[0] - secs[1]
    # line 2 is 10 mm at 10 mm/s: 1e-4 relative is 0.1 ms, a twentieth of a 2 ms cycle
    for line in (2, 3):  # a middle line, and the last one (the end of the run is not whole cycles either)
        assert 0 < change[line] < machine.ipo_cycle_s / 2
        assert change[line] == pytest.approx(10.0 / 10.0 * 1e-4, rel=0.05)
