"""Endless loops: a jump back that repeats an earlier state is an error at once; a loop whose
state keeps changing stops at the loop limit; loops that end are never touched."""

from __future__ import annotations

import pytest
from hypothesis import given, strategies as st

import controller.nc.interpreter as interpreter
from controller.errors import NcProgramErrors
from controller.nc import Dialect, read_program
from controller.nc.interpreter import LOOP_LIMIT, Interpreter
from controller.nc.source import LineSource


def _read(text: str, dialect: str, **kw):
    interp = Interpreter(LineSource("t.nc", text.encode()), Dialect(dialect), **kw)
    blocks = list(interp.run())
    return interp, blocks


@pytest.mark.parametrize("text, dialect, jump_line, target", [
    ("G1 F100\nLA: X1\nX2\nGOTOB LA\nM30", "sinumerik", 4, 2),  # motion, but back where it was
    ("G1 F100\nLA:\nGOTOB LA\nM30", "sinumerik", 3, 2),  # no motion at all
    ("G1 F100\nWHILE 1\nX1\nENDWHILE\nM30", "sinumerik", 4, 2),
    ("G1 F100\nLOOP\nX1\nY1\nENDLOOP", "sinumerik", 5, 2),
    ("G1 F100\nREPEAT\nX1\nUNTIL 0\nM30", "sinumerik", 4, 3),
    ("G1 F100\nR1=1\nLA: R1=-R1\nGOTOB LA", "sinumerik", 4, 3),  # period 2: R1 = -1, 1, -1, ...
    ("G1 F100\nN10 X1\nX2\nGOTO 10\nM30", "fanuc", 4, 2),
    ("#1=1\nG1 F100\nWHILE [#1 GT 0] DO1\nX1\nEND1\nM30", "fanuc", 5, 3),
    ("O1\nG1 F100\nN5 M98 P100\nGOTO 5\nM30\nO100\nX1\nM99", "fanuc", 8, 4),  # found at the return
])
def test_a_jump_back_into_the_same_state_is_an_endless_loop_at_once(text, dialect, jump_line, target):
    interp, _ = _read(text, dialect)
    (e,) = interp.errors
    assert e.message.startswith(f"endless loop: the jump back to line {target} comes again with the same position")
    assert e.loc.line == jump_line and e.loc.text == text.splitlines()[jump_line - 1]
    assert interp.executed < 100  # a few passes, not the loop limit


def test_loops_that_end_are_read_completely():
    text = ("G1 F100\nR1=0\nWHILE R1<400\nR1=R1+1\nX=R1\nENDWHILE\nFOR R2=1 TO 50\nY=R2\nENDFOR\n"
            "R3=0\nLA: R3=R3+1\nZ=R3\nIF R3<30 GOTOB LA\nLB: X0\nX1\nR4=R4+1\nIF R4<3 GOTOB LB\nM30")
    prog = read_program("t.mpf", text=text)
    xs = [b.end_mm for b in prog.blocks]
    assert len(xs) == 400 + 50 + 30 + 6 + 1  # the moves and M30's stop
    assert prog.lines_read == 2 + 400 * 4 + 1 + 1 + 50 * 2 + 1 + 30 * 3 + 3 * 4 + 1


def test_a_subprogram_repeated_with_the_same_state_is_not_a_loop():
    """``M98 P100 L3``: the repeat count is state, so the three passes differ."""
    interp, blocks = _read("O1\nG1 F100\nM98 P100 L3\nM30\nO100\nG91 X1\nM99", "fanuc")
    assert not interp.errors and [b.end_mm[0] for b in blocks[:3]] == [1.0, 2.0, 3.0]


def test_the_loop_limit_names_the_last_jump_back_and_can_be_raised():
    text = "G1 F100\nLA: R1=R1+1\nX=R1\nIF R1<5000 GOTOB LA\nM30"
    with pytest.raises(NcProgramErrors) as info:
        read_program("t.mpf", text=text, loop_limit=2000)
    (e,) = info.value.errors
    assert (e.loc.line, e.loc.column) == (4, 1) and "--loop-limit" in e.message
    assert len(read_program("t.mpf", text=text, loop_limit=20_000).blocks) == 5001
    assert LOOP_LIMIT == 50_000


def test_progress_is_reported_every_so_many_lines(monkeypatch):
    monkeypatch.setattr(interpreter, "PROGRESS_LINES", 100)
    calls = []
    text = "".join(f"G1 X{i} F100\n" for i in range(1050))
    interp, blocks = _read(text, "sinumerik", progress=lambda *a: calls.append(a))
    assert len(blocks) == 1050 and [c[0] for c in calls] == list(range(100, 1001, 100))
    assert all(0 < read <= total == len(text) for _, read, total in calls)


# A jump back must never be called endless when the program ends: the same programs read with
# the state check switched off (only a generous limit) must give the same blocks.
_LINES = ["R1=R1+1", "R2=R2-1", "R1=0", "X=R1", "Y=R2", "X1", "Z2", "IF R1>3 GOTOF END", "IF R2<-2 GOTOF END",
          "R2=R1*2", "R1=R1-1", "G91 X1", "G90"]


@given(st.lists(st.sampled_from(_LINES), min_size=1, max_size=6), st.integers(0, 2))
def test_the_state_check_only_stops_programs_that_would_never_end(body, extra):
    text = "\n".join(["G1 F100", "LA:", *body, "GOTOB LA", "END: M30"])
    checked, blocks = _read(text, "sinumerik", loop_limit=3000)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Interpreter, "_jumped_back", lambda self, line, text: False)
        plain, plain_blocks = _read(text, "sinumerik", loop_limit=3000)
    if plain.errors:  # it ran into the limit: endless (or longer than 3000 lines)
        assert checked.errors and "endless loop" in checked.errors[0].message
    else:
        assert not checked.errors and blocks == plain_blocks
