"""Scanner (line -> words) and the call-argument splitter."""

from __future__ import annotations

import pytest

from controller.errors import NcProgramErrors
from controller.nc import read_program
from controller.nc.expr import MAX_NUMBER
from controller.nc.words import ADDR, CALL, FLOW, KEYWORD, LABEL, NAMED, PROGRAM, ScanError, scan_line, split_args
from tests.nc.reading import ends


def _no_variables(name: str, column: int) -> float:
    raise AssertionError(f"no lookup expected, got {name}")


# ------------------------------------------------------------- via the reader
def test_comments_numbers_and_markers_are_skipped():
    text = "%_N_PART_MPF\n;$PATH=/_N_MPF_DIR\nN10 G1 X1 F100 ; go\n(CAM comment) N20 Y2\nMSG(\"hello; world\")\n%\n"
    assert ends(text) == [(1, 0, 0), (1, 2, 0)]


def test_lowercase_and_no_spaces():
    assert ends("g1x1.5y-2.f600\nx.5", "fanuc") == [(1.5, -2, 0), (0.5, -2, 0)]


def test_space_between_letter_and_value_iso():
    assert ends("G0 X -5 Y 0 Z 0 F 200", "fanuc") == [(-5, 0, 0)]


# ------------------------------------------------------------- scan_line
def test_sinumerik_word_kinds_and_columns():
    words = scan_line('N10 LA1: G1 X=AC(5) CR=2 R1=3 SOFT CYCLE832(0.1, 1) MSG("a;b")', False, _no_variables)
    assert [(w.kind, w.key) for w in words] == [
        (ADDR, "N"), (LABEL, "LA1"), (ADDR, "G"), (NAMED, "X"), (NAMED, "CR"), (NAMED, "R1"), (KEYWORD, "SOFT"),
        (CALL, "CYCLE832"), (CALL, "MSG")]
    x = words[3]
    assert (x.value, x.mode, x.column, x.text) == (5.0, "AC", 12, "X=AC(5)")
    assert words[7].args == "0.1, 1"


def test_sinumerik_control_statement_takes_the_rest_of_the_line():
    (n, flow) = scan_line("N5 IF R1>2 GOTOF LA", False, lambda name, col: 0.0)
    assert (flow.kind, flow.key, flow.column, flow.text) == (FLOW, "IF", 3, "IF R1>2 GOTOF LA")


def test_iso_parameters_and_program_numbers():
    values = {"#1": 2.0}
    words = scan_line("O100 #2=[#1*3] X#2 Y[#1+1]", True, lambda name, col: values.get(name, 0.0))
    assert [(w.kind, w.key, w.value) for w in words] == [
        (PROGRAM, "O", 100.0), (NAMED, "#2", 6.0), (ADDR, "X", 0.0), (ADDR, "Y", 3.0)]


@pytest.mark.parametrize("text,iso,column", [("G1 X1 (open", True, 6), ("G1 X=AC(1", False, 7), ("G1 ?", False, 3)])
def test_syntax_errors_name_their_column(text, iso, column):
    with pytest.raises(ScanError) as info:
        scan_line(text, iso, _no_variables)
    assert info.value.column == column


# ------------------------------------------------------------- split_args
@pytest.mark.parametrize("text,pieces", [
    ("", [""]),
    ("0.01, 1", ["0.01", " 1"]),
    ("1,(2,3),[4,5]", ["1", "(2,3)", "[4,5]"]),
    ('"a,b",c', ['"a,b"', "c"]),
    ("A=1, B=SIN(30,2)", ["A=1", " B=SIN(30,2)"]),
    (",,", ["", "", ""]),
])
def test_split_args_splits_at_top_level_commas_only(text, pieces):
    assert split_args(text) == pieces


# --- numbers are checked where they enter: finite and within the NC value range ---------------

@pytest.mark.parametrize("dialect, line, column", [
    ("sinumerik", "G1 X1" + "0" * 5_000_000 + " F1000", 4),  # 5,000,000 digits: not inf, a located error
    ("fanuc", "G1 X1" + "0" * 5_000_000 + " F1000", 4),
    ("sinumerik", "G1 X1000000000 F1000", 4),
    ("fanuc", "G1 X-1000000000 F1000", 4),
    ("sinumerik", "G1 X1 F1" + "0" * 400, 7),
    ("fanuc", "N" + "9" * 400 + " G1 X1 F100", 1),
    ("sinumerik", "G1 X1 Y2 Z3 A1" + "0" * 400 + " F100", 13),  # a line for the scanner (A)
    ("sinumerik", "G1 X=(1" + "0" * 400 + ") F100", 7),
    ("fanuc", "G1 X[1" + "0" * 400 + "] F100", 6),
    ("sinumerik", "G1 X=AC(2" + "0" * 400 + ") F100", 9),
    ("sinumerik", "G2 X1 Y0 CR=1" + "0" * 20 + " F100", 13),
    ("fanuc", "G2 X1 Y0 R1" + "0" * 20 + " F100", 10),
    ("fanuc", "#1=1" + "0" * 20, 4),
    ("fanuc", "O" + "9" * 5000, 2),
    ("fanuc", "#" + "9" * 5000 + "=1", 2),
])
def test_a_number_outside_the_value_range_is_a_located_error(dialect, line, column):
    with pytest.raises(NcProgramErrors) as info:
        read_program("t.nc", text=line, dialect=dialect)
    (e,) = info.value.errors
    assert "out of range (at most 1e+09 in magnitude)" in e.message
    assert (e.loc.line, e.loc.column) == (1, column)
    assert len(e.render()) < 600  # the message shows a piece of a long line, not all of it


@pytest.mark.parametrize("dialect", ["sinumerik", "fanuc", "linuxcnc"])
def test_numbers_just_inside_the_range_and_long_small_ones_are_read(dialect):
    prog = read_program("t.nc", text="G1 X999999999.9 Y0.000000000000000000001 F100\nX-999999999", dialect=dialect)
    assert [b.end_mm[0] for b in prog.blocks] == [999999999.9, -999999999.0]
    assert MAX_NUMBER == 1e9
