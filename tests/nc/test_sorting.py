"""Step 2: words sorted by job; duplicates and conflicts are errors, nothing is changed."""

from __future__ import annotations

import pytest

from controller.nc import Dialect
from controller.nc.block_error import BlockError
from controller.nc.sorting import sort_words
from controller.nc.source import LineSource
from controller.nc.state import ReaderState
from controller.nc.words import scan_line
from tests.nc.reading import errors


def _sort(text: str, dialect: Dialect = Dialect.SINUMERIK, declared: tuple[str, ...] = ()):
    state = ReaderState(LineSource("t", b""), dialect)
    state.declared.update(declared)
    return sort_words(scan_line(text, dialect.iso, lambda name, column: 0.0), state), state


def test_words_go_to_their_jobs():
    s, state = _sort('N10 G1 G17 X1 CR=2 R1=3 M3 M8 SOFT CYCLE832(0.1,1) L54 IF R1>2 GOTOF A')
    assert {g: meaning for g, (meaning, _) in s.gwords.items()} == {"motion": "G1", "plane": "XY"}
    assert sorted(s.addr) == ["CR", "X"]
    assert [code for code, _ in s.mcodes] == [3, 8]
    assert [w.key for w in s.keywords] == ["SOFT"] and [w.key for w in s.calls] == ["CYCLE832", "L"]
    assert [(w.key, w.value) for w in s.assigns] == [("R1", 3.0)]
    assert s.flow.key == "IF" and s.block_number == 10
    assert state.vars == {} and state.line_vars == {}  # nothing is assigned while sorting


def test_a_declared_name_is_a_variable_not_an_address():
    s, _ = _sort("CR=2", declared=("CR",))
    assert s.addr == {} and [w.key for w in s.assigns] == ["CR"]


def test_frame_words_share_a_block_and_the_last_one_counts():
    s, _ = _sort("G53 G92 X0", Dialect.FANUC)
    assert s.gwords["frame"][0] == "SET_POSITION"


def test_noop_and_warn_groups_end_here():
    s, state = _sort("G40 G41 G1 X1")
    assert list(s.gwords) == ["motion"]
    assert [w.message for w in state.warnings] == [
        "cutter radius compensation left is not applied: the path is the programmed contour"]


@pytest.mark.parametrize("text,dialect,needle", [
    ("G1 X1 X2", Dialect.SINUMERIK, "X is programmed twice"),
    ("G1 G2 X1", Dialect.SINUMERIK, "same G group (motion)"),
    ("G17 G18", Dialect.FANUC, "same G group (plane)"),
    ("G123", Dialect.SINUMERIK, "unsupported G code G123"),
    ("G87 X1", Dialect.FANUC, "back boring cycle G87"),
    ("M1.5", Dialect.FANUC, "bad M code"),
    ("O100", Dialect.SINUMERIK, "O is not a Sinumerik address"),
    ("R5", Dialect.SINUMERIK, "R needs a parameter number"),
    ('TEXT="a"', Dialect.SINUMERIK, "cannot take a string"),
])
def test_conflicts_and_refusals_are_block_errors(text, dialect, needle):
    with pytest.raises(BlockError) as info:
        _sort(text, dialect)
    assert needle in info.value.message


def test_refused_words_are_errors_not_silent():
    assert "boring cycle G88" in errors("G88 X1 Y1 Z-1 R1 F100", "fanuc")[0].message  # G84 is modelled now
    assert "ROT" in errors("ROT Z45")[0].message
    assert "R=" in errors("G1 X0 F100\nG3 X70 Y10 R=5")[0].message
