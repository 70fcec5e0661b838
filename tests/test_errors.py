"""controller.errors: located messages show a window of long lines and never control characters."""

from __future__ import annotations

from hypothesis import given, strategies as st

from controller.errors import CncError, NcProgramError, SourceLocation, printable, shown_line


def test_a_short_line_is_shown_whole_with_the_caret_under_the_word():
    e = NcProgramError("bad", SourceLocation("p.nc", 3, 7, "G1 X1\tY2"), "Y2")
    assert e.render().splitlines() == ["p.nc:3:7: error: bad", "    G1 X1 Y2", "          ^^"]


def test_a_long_line_is_cut_around_the_column():
    text = "X" * 10_000 + " BAD " + "Y" * 10_000
    e = NcProgramError("bad word", SourceLocation("p.nc", 1, 10_002, text), "BAD")
    head, shown, caret = e.render().splitlines()
    assert head == "p.nc:1:10002: error: bad word"
    assert shown.startswith("    ...") and shown.endswith("...") and len(shown) < 120
    assert shown[caret.index("^"):][:3] == "BAD"


def test_control_characters_never_reach_the_terminal():
    e = NcProgramError("unexpected '\x1b'", SourceLocation("a\x07.nc", 1, 2, "X\x1b[2J\x00"), "\x1b")
    rendered = e.render()
    assert not any(ch < " " and ch != "\n" for ch in rendered)
    assert rendered.splitlines()[1] == "    X\ufffd[2J\ufffd"
    assert CncError("x\x9bq").render() == "error: x\ufffdq"


@given(st.text(max_size=400), st.integers(1, 500))
def test_the_caret_stays_under_its_column(text, column):
    shown, col = shown_line(text, column)
    assert len(shown) == len(printable(shown))
    if column <= len(text):
        assert shown[col - 1] == printable(text[column - 1])
