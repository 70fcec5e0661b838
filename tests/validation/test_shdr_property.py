"""Property: random garbage lines in a log are skipped (and the runs are unchanged) or refused
with a message located at a line of the log."""

from __future__ import annotations

import re

from hypothesis import given
from hypothesis import strategies as st

from controller.validation.shdr import NUMERIC_ITEMS, TEXT_ITEMS, LogError, find_runs, parse_shdr, parse_timestamp
from tests.validation.synthetic import run_events, shdr_text, stamp

CLEAN = shdr_text(run_events([(0.5, 7), (1.0, 8), (1.25, 9), (2.0, 12)], end_s=4.0,
                             extra=[(0.7, "Feed_Override", 80), (1.5, "Feed_Rate", 12.5)])).splitlines()
NO_BREAK = "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"
noise = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters=NO_BREAK), max_size=60)
ITEMS = ["Block_Number", "Feed_Rate", "Feed_Override", "Program_Status", "Spindle_Speed", "x", ""]
#: garbage that looks like SHDR: a real timestamp, an item (used, unknown or empty), a random value
structured = st.builds(lambda t, item, value: f"{stamp(t)}|{item}|{value}",
                       st.floats(0.0, 5.0), st.sampled_from(ITEMS), noise)
pipes = st.lists(noise, min_size=1, max_size=5).map("|".join)
garbage = st.one_of(noise, pipes, structured)


def summary(runs):
    return [(r.complete, round(r.total_s, 9), r.segment_line.tolist(), r.segment_t0_s.round(9).tolist(),
             r.feed_override.percent.tolist(), r.feed_rate_mm_s.tolist()) for r in runs]


def is_used_observation(line: str) -> bool:
    """An SHDR observation of an item the reader uses: accepting it may change the runs."""
    fields = line.strip().split("|")
    if len(fields) < 3 or parse_timestamp(fields[0]) is None:
        return False
    return any(fields[k].strip() in NUMERIC_ITEMS + TEXT_ITEMS for k in range(1, len(fields) - 1, 2))


CLEAN_RUNS = summary(find_runs(parse_shdr("\n".join(CLEAN))))


@given(st.lists(st.tuples(st.integers(0, len(CLEAN)), garbage), max_size=6))
def test_garbage_is_skipped_or_refused_at_a_located_line(insertions):
    lines = list(CLEAN)
    for position, text in sorted(insertions, key=lambda p: p[0], reverse=True):
        lines.insert(position, text)
    inserted = {k + 1 for k, line in enumerate(lines) if line not in CLEAN}
    try:
        log = parse_shdr("\n".join(lines), "g.shdr")
        runs = find_runs(log)
    except LogError as exc:
        match = re.match(r"^g\.shdr:(\d+): ", str(exc))
        assert match, str(exc)
        named = {int(match.group(1))} | {int(n) for n in re.findall(r"on line (\d+)", str(exc))}
        assert named & inserted, (str(exc), inserted)
        return
    assert set(log.skipped_first) <= inserted and log.skipped <= len(insertions)
    if not any(is_used_observation(lines[k - 1]) for k in inserted):
        assert summary(runs) == CLEAN_RUNS
