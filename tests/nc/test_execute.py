"""Step 4: frames, stops and program end, subprograms, order of block, commit, M codes and flow."""

from __future__ import annotations

import os
import subprocess
import sys

from controller.nc import Block, Motion, read_program
from tests.nc.reading import blocks, ends, errors


def test_trans_atrans_and_g92():
    assert ends("G1 F100\nTRANS X10\nX1\nATRANS Y5\nX2 Y0\nTRANS\nX3") == [(11, 0, 0), (12, 5, 0), (3, 5, 0)]
    assert ends("G1 X5 F100\nG92 X0\nX1\nG92.1\nX1", "fanuc") == [(5, 0, 0), (6, 0, 0), (1, 0, 0)]
    assert ends("G1 F100\nTRANS Z10\nSUPA Z1\nZ2") == [(0, 0, 1), (0, 0, 12)]


def test_stops_and_program_end():
    bs = blocks("G1 X1 F100\nM0\nX2\nM30\nX99")
    assert [b.motion for b in bs] == [Motion.LINEAR, Motion.STOP, Motion.LINEAR, Motion.STOP]
    assert [b.stop_code for b in bs if b.motion is Motion.STOP] == ["M0", "M30"]


def test_a_stop_comes_after_the_move_of_its_block():
    bs = blocks("G1 X1 F100 M0\nX2 M30")
    assert [(b.motion, b.end_mm) for b in bs] == [
        (Motion.LINEAR, (1, 0, 0)), (Motion.STOP, (1, 0, 0)), (Motion.LINEAR, (2, 0, 0)), (Motion.STOP, (2, 0, 0))]


def test_ret_ends_the_program_at_once():
    bs = blocks("G1 X1 F100\nRET\nX2")
    assert [(b.motion, b.stop_code) for b in bs] == [(Motion.LINEAR, ""), (Motion.STOP, "M17")]


def test_cycle_moves_and_a_stop_in_one_block_are_separate_blocks():
    for code in ("M0", "M30"):
        bs = blocks(f"G0 Z10\nG81 X1 Y1 Z-1 R1 F100 {code}\nG80", "fanuc")
        assert all(isinstance(b, Block) for b in bs)
        assert [b.motion for b in bs[1:]] == [Motion.RAPID, Motion.RAPID, Motion.RAPID, Motion.LINEAR,
                                              Motion.RAPID, Motion.STOP]
        assert bs[-1].stop_code == code


def test_m98_subprogram_calls_with_repeats():
    text = "G0 X0 Y0 Z0\nM98 P10 L3\nM98 P20010\nM30\nO10\nG91 G0 X1\nM99\n"
    xs = [b.end_mm[0] for b in blocks(text, "fanuc") if b.motion is Motion.RAPID]
    assert xs == [0, 1, 2, 3, 4, 5]
    assert "O99" in errors("M98 P99\nM30", "fanuc")[0].message
    assert "M98 needs P" in errors("M98\nM30", "fanuc")[0].message


def test_m99_in_the_main_program_ends_it_with_a_warning():
    prog = read_program("t.nc", text="G1 X1 F100\nM99\nX2", dialect="fanuc")
    assert [b.motion for b in prog.blocks] == [Motion.LINEAR, Motion.STOP]
    assert "M99 in the main program" in prog.warnings[0].message


def test_reference_return_moves_via_the_intermediate_point_home_and_keeps_the_motion():
    prog = read_program("t.nc", text="G1 X5 F100\nG28 Z10\nX6", dialect="fanuc")
    # the default frame's home is the origin: Z goes there after the intermediate point
    assert [(b.motion, b.end_mm) for b in prog.blocks] == [
        (Motion.LINEAR, (5, 0, 0)), (Motion.RAPID, (5, 0, 10)), (Motion.RAPID, (5, 0, 0)),
        (Motion.LINEAR, (6, 0, 0))]
    assert not any("reference point return" in w.message for w in prog.warnings)


def test_arc_words_without_a_motion_are_an_error():
    assert "CR without a motion" in errors("G1 F100\nCR=5")[0].message


def test_extra_axis_warnings_come_in_line_order_whatever_the_hash_seed():
    code = ("from controller.nc import read_program; p = read_program('t.mpf', text='G1 X1 C=5 A=3 B2 F100', "
            "dialect='sinumerik'); print([w.message.split()[1] for w in p.warnings])")
    for seed in ("1", "2", "3"):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                             env={**os.environ, "PYTHONHASHSEED": seed}).stdout
        assert out.strip() == "['C', 'A', 'B']"
