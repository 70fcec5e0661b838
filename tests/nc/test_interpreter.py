"""The driver: blocks in order, line locations, error collection, warnings, endless loops."""

from __future__ import annotations

import pytest

from controller.errors import NcProgramErrors
from controller.nc import Dialect, Motion, read_program
from controller.nc.interpreter import MAX_ERRORS, Interpreter
from controller.nc.source import LineSource
from tests.nc.reading import blocks, ends, errors


def test_block_number_is_kept():
    (b,) = blocks("N120 G1 X1 F100")
    assert b.block_number == 120 and b.loc.line == 1


def test_source_location_has_line_text():
    b = blocks("\n\n  G1 X1 F60")[0]
    assert (b.loc.line, b.loc.text) == (3, "  G1 X1 F60")


def test_modal_motion_and_feed():
    bs = blocks("G1 X1 F600\nY2\nG0 Z5\nX0")
    assert [b.motion for b in bs] == [Motion.LINEAR, Motion.LINEAR, Motion.RAPID, Motion.RAPID]
    assert bs[1].feed_mm_s == pytest.approx(10.0)
    assert bs[1].start_mm == (1.0, 0.0, 0.0)


def test_incremental_and_ac_ic():
    assert ends("G91 G1 X1 Y1 F100\nX1\nX=AC(5) Y=IC(-1)\nG90 X=IC(2)") == [
        (1, 1, 0), (2, 1, 0), (5, 0, 0), (7, 0, 0)]


def test_start_position():
    (b,) = blocks("G91 G1 X1 F100", start_mm=(10.0, 20.0, 30.0))
    assert b.start_mm == (10, 20, 30) and b.end_mm == (11, 20, 30)


def test_block_skip_is_executed_with_a_warning():
    prog = read_program("t.nc", text="G1 F100\n/X1", dialect="sinumerik")
    assert [b.end_mm for b in prog.blocks] == [(1, 0, 0)]
    assert prog.warnings[0].loc.column == 1 and "block skip" in prog.warnings[0].message


def test_a_loop_that_never_repeats_its_state_stops_at_the_loop_limit():
    """A counter without an end: the state differs at every pass, so only the limit stops it,
    once the executed lines pass the lines of the file by the limit (tests/nc/test_loops.py has the rest)."""
    src = LineSource("loop.mpf", b"G1 F100\nLA: R1=R1+1\nX=R1\nGOTOB LA\n")
    interp = Interpreter(src, Dialect.SINUMERIK, loop_limit=1000)
    list(interp.run())
    (e,) = interp.errors
    assert "endless loop? more than 1000 lines executed again (the loop back to line 2)" in e.message
    assert (e.loc.line, e.loc.text) == (4, "GOTOB LA")
    assert interp.executed == src.lines_known + 1000 + 1 == 1005


def test_error_names_line_column_and_word_with_a_caret():
    (e,) = errors("G1 X1 F100\nG1 X2 G2 Y3")
    assert (e.loc.line, e.loc.column) == (2, 7)
    rendered = e.render()
    assert rendered.splitlines()[0].startswith("t.nc:2:7: error:")
    assert rendered.splitlines()[-1] == "          ^^"


def test_at_most_20_errors_are_kept():
    with pytest.raises(NcProgramErrors) as info:
        read_program("t.nc", text="G123\n" * 50, dialect="sinumerik")
    assert len(info.value.errors) == 20 and info.value.total == 50
    assert MAX_ERRORS == 20
    assert "30 more" in info.value.render()


def test_unmodelled_words_warn_with_lines():
    prog = read_program("t.mpf", text="G54\nT1 M6\nS1000 M3\nG1 X1 F100 A30\nCYCLE800()\nM8", dialect="sinumerik")
    messages = " | ".join(w.message for w in prog.warnings)
    for needle in ("axis A", "CYCLE800"):
        assert needle in messages
    # M6 and M8 are machine functions now (EVENT blocks), M3 the modal spindle speed
    assert not any(code in messages for code in ("M6", "M3", "M8"))
    assert [b.stop_code for b in prog.blocks if b.motion is Motion.EVENT] == ["M6", "M8"]
    assert [b.modal.spindle_rpm for b in prog.blocks if b.motion is Motion.LINEAR] == [1000.0]
    assert [w.loc.line for w in prog.warnings] == [4, 5]  # G54 (line 1) is modelled too


def test_program_end_stops_reading():
    interp = Interpreter(LineSource("t.mpf", b"G1 X1 F100\nM30\nX2\nX3\n"), Dialect.SINUMERIK)
    assert [b.motion for b in interp.run()] == [Motion.LINEAR, Motion.STOP]
    assert interp.executed == 2
