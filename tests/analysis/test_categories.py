"""The machine cycle's times, end to end: each event adds its time, categories sum to the cycle time.

Analytic per event (the holds are whole IPO cycles of the kx10 model: 2 ms), a cross-check of
the counted categories against a row-by-row classification of the set-point stream, and
random event programs (hypothesis)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.analysis.categories import time_by_category
from controller.ipo.setpoints import SetpointStream, dwells, path_position
from controller.path.events import CATEGORIES
from controller.simulate import simulate
from machine_models import load_machine

#: kx10 with every event time 0 and no spindle wait (the reference runs), then the times under test
_ZERO = ["cycle.tool_change_s=0", "cycle.spindle_stop_s=0", "cycle.program_stop_s=0", "cycle.coolant_s=0",
         "cycle.program_start_s=0", "cycle.program_end_s=0"]


def _machine(*overrides, accel=None):
    m = load_machine("kx10", [*_ZERO, *overrides])
    return dataclasses.replace(m, cycle=dataclasses.replace(m.cycle, spindle_accel_rpm_s=accel))


def _run(text, machine, dialect="fanuc"):
    from controller.nc import read_program

    return simulate(read_program("t.nc", text=text, dialect=dialect), machine)


def _cat(result):
    return result.metrics["cycle_time_by_category_s"]


BASE = "G21 G90\nG0 X10 Y0 Z5\nG1 Z0 F600\nG1 X40\n{event}\nG1 Y30\nG0 Z20\nM30\n"


def test_a_tool_change_adds_exactly_its_time():
    t_cycle = load_machine("kx10").ipo_cycle_s
    # 1e-9 s: the event exists (the path stops there) but holds no whole cycle
    tiny = _run(BASE.format(event="T2 M6"), _machine("cycle.tool_change_s=1e-9"))
    five = _run(BASE.format(event="T2 M6"), _machine("cycle.tool_change_s=5"))
    assert five.metrics["cycle_time_s"] - tiny.metrics["cycle_time_s"] == pytest.approx(5.0, abs=1e-9)
    assert _cat(five)["tool_change"] == pytest.approx(5.0, abs=1e-12) and _cat(tiny)["tool_change"] == 0.0
    assert _cat(five)["feed"] == _cat(tiny)["feed"] and _cat(five)["rapid"] == _cat(tiny)["rapid"]
    # T alone only preselects: no event, the path of the program without it
    pre = _run(BASE.format(event="T2"), _machine("cycle.tool_change_s=5"))
    plain = _run(BASE.format(event=""), _machine("cycle.tool_change_s=5"))
    assert pre.metrics["cycle_time_s"] == plain.metrics["cycle_time_s"]
    assert round(5.0 / t_cycle) * t_cycle == pytest.approx(5.0)


def test_zero_times_are_no_events_and_move_nothing():
    text = BASE.format(event="M5 M9\nM8 T3 M6\nM1")
    events = _run(text, _machine())
    plain = _run(BASE.format(event=""), _machine())
    for key in ("cycle_time_s", "ipo_cycles", "max_contour_error_mm", "feed_dips"):
        assert events.metrics[key] == plain.metrics[key]
    assert [e.kind for e in events.path.events] == ["program_end"]


def test_first_feed_move_after_m3_waits_for_the_spindle_and_rapids_do_not():
    text = "G21 G90\nM3 S12000\nG0 X10 Y0 Z5\nG1 Z0 F600\nG1 X40\nS6000\nG0 Z10\nG1 Z0\nM30\n"
    run = _run(text, _machine(accel=4000.0))
    waits = [e for e in run.path.events if e.kind == "spindle"]
    assert [(e.line, e.code, e.dwell_s) for e in waits] == [(4, "S12000", 12000 / 4000.0), (8, "S6000", 6000 / 4000.0)]
    # the G0 of line 3 does not wait: the first wait is at the start of the G1, after the rapid
    assert waits[0].s_mm == pytest.approx(float(np.linalg.norm([10, 0, 5])))
    assert _cat(run)["spindle"] == pytest.approx(3.0 + 1.5, abs=1e-12)
    # M4 after M3 reverses the spindle: 2 S; M5 then M3 starts from 0 again
    rev = _run("G0 X1\nM3 S1000\nG1 X2 F600\nM4\nG1 X3\nM5\nM3\nG1 X4\nM30", _machine(accel=1000.0))
    assert [e.dwell_s for e in rev.path.events if e.kind == "spindle"] == [1.0, 2.0, 1.0]


def test_next_move_spindle_waits_hold_the_first_move_after_the_m3_block_with_the_settle_time():
    """spindle_wait = "next_move" (the NIST Hurco): the G0 carrying M3 moves at once, the next move
    (a G0 too) waits |ΔS|/accel + spindle_settle_s; M5 then the next M3 block start from 0 again."""
    text = ("G21 G90\nG0 X10 Y0 Z50 S12000 M3\nG0 Z5 M8\nG1 Z0 F600\nG1 X40\nG0 Z50\nM5\n"
            "G0 X0 S6000 M3\nG0 Z5\nG1 Z0\nM30\n")
    m = _machine("cycle.spindle_wait=next_move", "cycle.spindle_settle_s=0.5", accel=4000.0)
    run = _run(text, m)
    waits = [e for e in run.path.events if e.kind == "spindle"]
    assert [(e.line, e.code, e.dwell_s) for e in waits] == [(3, "S12000", 12000 / 4000.0 + 0.5),
                                                            (9, "S6000", 6000 / 4000.0 + 0.5)]
    assert waits[0].s_mm == pytest.approx(float(np.linalg.norm([10, 0, 50])))  # after the M3 block's G0
    assert _cat(run)["spindle"] == pytest.approx(3.5 + 2.0, abs=1e-12)
    # the same program in "feed" mode: the G1s wait for their own block's speed, without the G0s
    feed = _run(text, _machine("cycle.spindle_settle_s=0.5", accel=4000.0))
    assert [(e.line, e.dwell_s) for e in feed.path.events if e.kind == "spindle"] == [(4, 3.5), (10, 2.0)]


def test_m1_is_off_by_default_and_stops_with_the_switch():
    text = BASE.format(event="M1")
    off = _run(text, _machine("cycle.program_stop_s=4"))
    on = _run(text, _machine("cycle.program_stop_s=4", "cycle.optional_stop=true"))
    assert not [e for e in off.path.events if e.code == "M1"]
    (stop,) = [e for e in on.path.events if e.code == "M1"]
    assert (stop.kind, stop.dwell_s, stop.category) == ("stop", 4.0, "other")
    assert _cat(on)["other"] == pytest.approx(4.0, abs=1e-12) and _cat(off)["other"] == 0.0


def test_m0_coolant_start_and_end_are_other_g4_is_dwell():
    m = _machine("cycle.program_stop_s=3", "cycle.coolant_s=0.5", "cycle.program_start_s=1.5",
                 "cycle.program_end_s=2.5", "cycle.spindle_stop_s=1.25")
    run = _run(BASE.format(event="M8\nG4 P750\nM0\nM5"), m)
    cat = _cat(run)
    assert cat["other"] == pytest.approx(3 + 0.5 + 1.5 + 2.5, abs=1e-12)
    assert cat["dwell"] == pytest.approx(0.75, abs=1e-12) and cat["spindle"] == pytest.approx(1.25, abs=1e-12)
    assert run.metrics["dwell_time_s"] == pytest.approx(sum(cat[k] for k in CATEGORIES[2:]), abs=1e-9)


def _by_rows(result):
    """The categories by visiting every row of the run's set-point stream."""
    path, plan, t_cycle = result.path, result.plan, result.machine.ipo_cycle_s
    stream = SetpointStream(plan, path_position(path), t_cycle, dwells(path.events, t_cycle))
    held = stream.held_rows(0, stream.n_rows)
    rows = stream.rows(0, stream.n_rows)
    rapid = path.rapid_at(rows.s_mm, sorted_input=True)
    out = dict.fromkeys(CATEGORIES, 0.0)
    for r in range(1, stream.n_rows):
        name = stream.holds[held[r]].category if held[r] >= 0 else ("rapid" if rapid[r] else "feed")
        out[name] += t_cycle
    return out, stream.n_rows


def test_counted_categories_equal_the_row_by_row_classification():
    m = _machine("cycle.tool_change_s=0.5", "cycle.coolant_s=0.1", "cycle.program_start_s=0.2",
                 "cycle.program_end_s=0.3", accel=20000.0)
    text = "G0 X5 Y5 Z2\nM3 S8000 M8\nG1 Z-1 F300\nG2 X15 Y5 R5\nG0 Z5\nT2 M6\nG0 X20\nG1 Z0\nG4 P200\nG1 X30 Y20\nM30"
    run = _run(text, m)
    rows, n = _by_rows(run)
    assert n == run.report.ipo_cycles
    cat = _cat(run)
    for name in CATEGORIES:
        assert cat[name] == pytest.approx(rows[name], abs=1e-9), name
    assert sum(cat.values()) == pytest.approx(run.metrics["cycle_time_s"], abs=1e-9)
    assert time_by_category(run.path, run.plan, m.ipo_cycle_s) == cat


_EVENTS = st.sampled_from(["M6", "T4 M6", "M3 S{s}", "M4 S{s}", "S{s}", "M5", "M8", "M9", "M1", "M0", "G4 P{p}"])
_MOVES = st.sampled_from(["G0 X{x} Y{y}", "G1 X{x} Y{y} F{f}", "G1 Z{z} F{f}", "G0 Z{z}", "G2 X{x} Y{y} R30 F{f}"])


@settings(max_examples=12, deadline=None)
@given(st.lists(st.tuples(st.one_of(_EVENTS, _MOVES), st.integers(0, 40), st.integers(0, 40),
                          st.integers(100, 3000)), min_size=2, max_size=10),
       st.booleans())
def test_categories_sum_to_the_cycle_time(steps, optional_stop):
    lines = ["G21 G90 G0 X0 Y0 Z0", "G1 X1 F1000"]
    for template, a, b, c in steps:
        lines.append(template.format(x=a, y=b, z=-a / 10, f=c, s=c * 4, p=c))
    lines.append("G1 X50 Y50 F1000\nM30")
    m = _machine("cycle.tool_change_s=0.3", "cycle.coolant_s=0.05", "cycle.program_stop_s=0.2",
                 "cycle.spindle_stop_s=0.1", "cycle.program_start_s=0.01", "cycle.program_end_s=0.02",
                 f"cycle.optional_stop={str(optional_stop).lower()}", accel=50000.0)
    run = _run("\n".join(lines), m)
    cat = _cat(run)
    assert set(cat) == set(CATEGORIES) and all(v >= 0 for v in cat.values())
    assert abs(sum(cat.values()) - run.metrics["cycle_time_s"]) <= m.ipo_cycle_s


@pytest.mark.parametrize("feed_words", ["G94 F600", "G95 F1"])  # S600 x pitch 1 mm: 600 mm/min either way
def test_tapping_time_from_feed_pitch_and_reversal(feed_words):
    g, f = feed_words.split()
    text = f"G21 {g} G0 X0 Y0 Z10\nM3 S600\nG98 G84 X10 Y0 R2 Z-10 {f}\nG80\nM30"
    run = _run(text, _machine("cycle.tapping_reversal_s=0.4"))
    cat = _cat(run)
    assert cat["spindle"] == pytest.approx(2 * 0.4, abs=1e-12)  # the reversals at Z and at R
    tapping = 2 * 12.0 / (600 * 1.0 / 60)  # 12 mm in and out at S x pitch = 10 mm/s
    assert tapping <= cat["feed"] <= tapping + 0.2  # + the ramps and the stops at Z and R
    # the same moves written out, a G4 of the reversal time where the spindle reverses
    explicit = ("G21 G94 G0 X0 Y0 Z10\nM3 S600\nG0 X10 Y0\nG0 Z2\nG1 Z-10 F600\nG4 P400\nG1 Z2\nG4 P400\n"
                "G0 Z10\nM30")
    ref = _cat(_run(explicit, _machine("cycle.tapping_reversal_s=0.4")))
    assert (cat["feed"], cat["rapid"], cat["spindle"]) == (ref["feed"], ref["rapid"], ref["dwell"])
    reversals = [e for e in run.path.events if e.category == "spindle"]
    assert [e.line for e in reversals] == [3, 3] and reversals[1].s_mm - reversals[0].s_mm == pytest.approx(12.0)
