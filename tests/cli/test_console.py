"""The shared console helpers: durations as h:mm:ss.s."""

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
