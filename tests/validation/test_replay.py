"""Override replay: log segments -> blocks, the time-weighted mean override per block, the transformed program."""

from __future__ import annotations

import dataclasses

import pytest

from controller.nc import read_program
from controller.nc.blocks import Motion
from controller.simulate import simulate
from controller.validation.replay import (
    apply_overrides, block_overrides, block_segments, rapid_overrides, segment_means,
)
from controller.validation.shdr import find_runs, parse_shdr
from machine_models import load_machine
from tests.validation.synthetic import run_events, shdr_text

PROGRAM = """%
O0001
T3M6
G0X10Y0S1000M3
G1X20F600
X30
X40
G0X0
M30
"""


def one_run(events):
    (run,) = find_runs(parse_shdr(shdr_text(events)))
    return run


@pytest.fixture
def program(tmp_path):
    path = tmp_path / "p.nc"
    path.write_text(PROGRAM)
    return read_program(path)


def test_blocks_are_matched_to_the_segments_they_ran_in(program):
    assert [b.line for b in program.blocks] == [3, 4, 5, 6, 7, 8, 9]
    # line 3 (T3M6) is the tool change's EVENT block; line 6 is never shown (its block ran in line 5's segment)
    run = one_run(run_events([(0.1, 3), (5.0, 4), (6.0, 5), (8.0, 7), (9.0, "UNAVAILABLE"), (9.5, 8),
                              (10.0, 9)], end_s=12.0))
    assert run.segment_line.tolist() == [0, 3, 4, 5, 7, -1, 8, 9]
    assert block_segments(program, run).tolist() == [1, 2, 3, 3, 4, 6, 7]


def test_a_loop_is_matched_pass_by_pass(tmp_path):
    path = tmp_path / "loop.mpf"
    path.write_text("R1=0\nMARKE1: G1 X=R1+10 F600\nR1=R1+1\nIF R1<2 GOTOB MARKE1\nG1 Y10\nM30\n")
    prog = read_program(path)
    assert [b.line for b in prog.blocks] == [2, 2, 5, 6]
    run = one_run(run_events([(1.0, 2), (2.0, 4), (2.1, 2), (3.0, 5), (4.0, 6)], end_s=5.0))
    assert block_segments(prog, run).tolist() == [1, 3, 4, 5]


def test_the_mean_override_of_each_block_and_the_transformed_program(program):
    run = one_run(run_events([(0.1, 3), (5.0, 4), (6.0, 5), (8.0, 6), (10.0, 7), (11.0, 8)], end_s=12.0,
                             extra=[(7.0, "Feed_Override", 50), (9.0, "Feed_Override", 100),
                                    (10.5, "Feed_Override", 80)]))
    ov = block_overrides(program, run)
    # line 5: 6..8 s, 100 % for 1 s then 50 % for 1 s; line 6: 8..10 s, 50 % then 100 %; line 7: 100 %, 80 %
    assert ov.feed.tolist() == pytest.approx([1.0, 1.0, 0.75, 0.75, 0.9, 0.8, 0.8])  # (the M6 block first)
    assert ov.rapid == 1.0 and not ov.rapid_varies and not ov.identity and not ov.warnings()
    replayed = apply_overrides(program, ov)
    for before, after, f in zip(program.blocks, replayed.blocks, ov.feed):
        scaled = before.motion in (Motion.LINEAR, Motion.ARC_CW, Motion.ARC_CCW, Motion.SPLINE)
        assert after.feed_mm_s == pytest.approx(before.feed_mm_s * (f if scaled else 1.0))
        assert after._replace(feed_mm_s=before.feed_mm_s) == before
    assert replayed.file == program.file and replayed.dialect == program.dialect


def test_a_replayed_override_is_the_same_as_the_programmed_feed_scaled(tmp_path, program):
    """Cross-check: 50 % over the whole run simulates exactly like the program written at half the feed."""
    run = one_run(run_events([(0.1, 3)], end_s=20.0, extra=[(-1.0, "Feed_Override", 50)]))
    ov = block_overrides(program, run)
    assert ov.feed[1:5].tolist() == [0.5] * 4
    half = tmp_path / "half.nc"
    half.write_text(PROGRAM.replace("F600", "F300"))
    machine = load_machine("kx10")
    a = simulate(apply_overrides(program, ov), machine).metrics["cycle_time_s"]
    b = simulate(read_program(half), machine).metrics["cycle_time_s"]
    assert a == b


def test_a_segment_at_zero_takes_the_next_non_zero_value(program):
    run = one_run(run_events([(0.1, 3), (5.0, 4), (6.0, 5), (7.0, 6), (9.0, 7)], end_s=12.0,
                             extra=[(5.9, "Feed_Override", 0), (7.5, "Feed_Override", 40)]))
    means = segment_means(run.feed_override, run)
    # line 5's segment (6..7 s) is all at 0 %: the first non-zero value after it is 40 %
    assert means[3] == 40.0
    assert means[4] == pytest.approx((0.5 * 0 + 1.5 * 40) / 2.0)  # line 6: a pause at 0 % inside
    paused = one_run(run_events([(1.0, 4)], end_s=2.0, extra=[(-1, "Feed_Override", 30), (0.5, "Feed_Override", 0)]))
    assert segment_means(paused.feed_override, paused)[1] == 30.0  # none after: the last non-zero before


def test_rapid_override(program):
    constant = one_run(run_events([(0.1, 3), (5.0, 4), (6.0, 5), (10.0, 8)], end_s=12.0,
                                  extra=[(-1.0, "Rapid_Override", 25)]))
    ov = block_overrides(program, constant)
    assert ov.rapid == 0.25 and not ov.rapid_varies and ov.feed.tolist() == [1.0] * 7
    machine = load_machine("kx10")
    assert rapid_overrides(machine.to_dict(), ov.rapid) == ["controller.rapid_feed_mm_s=125.0"]
    assert rapid_overrides(machine.to_dict(), 1.0) == []
    varying = one_run(run_events([(0.1, 3), (5.0, 4), (6.0, 5), (10.0, 8)], end_s=12.0,
                                 extra=[(10.5, "Rapid_Override", 50)]))
    ov = block_overrides(program, varying)
    # rapid blocks: line 4 (5..6 s at 100 %) and line 8 (10..12 s: 100 % for 0.5 s, 50 % for 1.5 s)
    assert ov.rapid_varies and ov.rapid == pytest.approx((1.0 * 100 + 2.0 * 62.5) / 3.0 / 100)
    assert "Rapid_Override changed during the run" in ov.warnings()[0]


def test_wrong_length_is_refused(program):
    ov = block_overrides(program, one_run(run_events([(0.1, 3)], end_s=1.0)))
    assert ov.identity
    with pytest.raises(ValueError, match="7 factors for 2 blocks"):
        apply_overrides(dataclasses.replace(program, blocks=program.blocks[:2]), ov)
