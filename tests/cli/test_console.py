"""The shared console helpers: durations as h:mm:ss.s, tables that fold at 80 columns."""

from __future__ import annotations

from hypothesis import given, strategies as st

from controller.cli.console import hms


def test_durations_read_as_hours_minutes_seconds():
    assert [hms(x) for x in (0.0, 5.826, 59.96, 65.3, 3599.95, 3600.0, 7 * 3600 + 62.04)] == [
        "0:00:00.0", "0:00:05.8", "0:01:00.0", "0:01:05.3", "1:00:00.0", "1:00:00.0", "7:01:02.0"]


@given(st.floats(0.0, 1e6, allow_nan=False))
def test_the_text_reads_back_as_the_duration_to_a_tenth(seconds):
    h, m, s = hms(seconds).split(":")
    assert 0 <= int(m) < 60 and 0.0 <= float(s) < 60.0 and len(m) == 2 and len(s) == 4
    assert abs(int(h) * 3600 + int(m) * 60 + float(s) - seconds) <= 0.05 + 1e-9 * seconds


def test_a_narrow_table_folds_its_long_cells_not_the_words_of_its_headers():
    from rich.console import Console

    from controller.cli.console import FoldTable

    t = FoldTable()
    headers = ("log#run", "measured", "predicted", "error %", "feed override", "used")
    for h in headers:
        t.add_column(h)
    t.add_row("box_op2_front.run10.shdr.txt#1" * 2, "112.50", "112.40", "-0.09", "100 %", "yes")
    console = Console(width=80, record=True)
    console.print(t)
    text = console.export_text()
    assert max(len(line) for line in text.splitlines()) <= 80
    words = {w for h in headers for w in h.split()}
    cells = {c.strip() for line in text.splitlines() for c in line.split("┃") if c.strip()}
    assert {w for w in words if any(w in c for c in cells)} == words  # every header word whole
