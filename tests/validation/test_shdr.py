"""The SHDR log reader and the runs it finds, on hand-made logs (and the NIST logs, read independently)."""

from __future__ import annotations

import datetime as dt
import numpy as np
import pytest

from controller.validation.shdr import (
    LINE_START, LINE_UNKNOWN, LogError, check_program_lines, find_runs, looks_like_shdr, parse_shdr,
    parse_timestamp, read_runs, read_shdr,
)
from tests.validation.synthetic import BASE_EPOCH_S, NIST, needs_nist, run_events, shdr_text, stamp


def runs_of(events, file="t.shdr"):
    return find_runs(parse_shdr(shdr_text(events), file))


def test_timestamps():
    assert parse_timestamp("1970-01-01T00:00:01Z") == 1.0
    assert parse_timestamp("2017-02-08T10:11:11.0781250Z") == pytest.approx(
        dt.datetime(2017, 2, 8, 10, 11, 11, 78125, tzinfo=dt.timezone.utc).timestamp(), abs=1e-6)
    assert parse_timestamp("1970-01-01T01:00:00+01:00") == 0.0
    assert parse_timestamp("1970-01-01T00:00:00.5") == 0.5  # no zone: UTC
    for bad in ("", "hello", "2017-13-01T00:00:00Z", "2017-02-31T00:00:00Z", "2017-02-08 10:61:00Z", "12:00:00",
                "2017-02-08T10:11:\u0661\u0662Z"):
        assert parse_timestamp(bad) is None
    assert parse_timestamp(stamp(12.25)) - BASE_EPOCH_S == pytest.approx(12.25, abs=1e-7)


def test_the_fast_timestamp_path_is_as_strict_as_the_slow_one():
    text = "\n".join(f"2017-02-08T10:11:{sec}Z|Block_Number|{k}" for k, sec in
                     enumerate(["11.5", "1e1", "12", "+5.0", "\u0661\u0662", "13.25"]))
    log = parse_shdr(text)
    assert log.skipped == 3 and log.skipped_first == (2, 4, 5)
    assert log.items["Block_Number"].value.tolist() == [0, 2, 5]


def test_one_run_total_segments_and_line_times():
    events = run_events([(0.5, 7), (3.0, 8), (3.25, 9), (4.0, 12)], end_s=10.0, start_s=0.0,
                        extra=[(1.0, "Feed_Rate", 12.5), (2.0, "Feed_Rate", "UNAVAILABLE")])
    (run,) = runs_of(events)
    assert run.complete and run.end_reason == "PROGRAM_COMPLETED" and run.index == 1
    assert run.total_s == pytest.approx(10.0)
    assert run.segment_line.tolist() == [LINE_START, 7, 8, 9, 12]
    assert run.segment_t0_s.tolist() == pytest.approx([0.0, 0.5, 3.0, 3.25, 4.0])
    assert run.segment_t1_s.tolist() == pytest.approx([0.5, 3.0, 3.25, 4.0, 10.0])
    sec = run.line_seconds(12)
    assert sec.shape == (13,) and sec.sum() == pytest.approx(run.total_s)
    assert sec[[0, 7, 8, 9, 12]] == pytest.approx([0.5, 2.5, 0.25, 0.75, 6.0])
    assert run.feed_rate_mm_s.tolist() == [12.5] and run.feed_rate_t_s == pytest.approx([1.0])
    assert run.feed_override.assumed_start and run.feed_override.percent.tolist() == [100.0]
    assert run.max_line == 12


def test_repeated_values_change_nothing():
    base = run_events([(1.0, 5), (2.0, 6)], end_s=4.0)
    repeated = run_events([(1.0, 5), (1.5, 5), (2.0, 6), (3.0, 6)], end_s=4.0,
                          extra=[(0.5, "Program_Status", "ACTIVE"), (2.5, "Program_Status", "ACTIVE"),
                                 (0.1, "Feed_Override", 100), (2.2, "Feed_Override", 100)])
    (a,), (b,) = runs_of(base), runs_of(repeated)
    assert a.segment_line.tolist() == b.segment_line.tolist() == [0, 5, 6]
    assert a.segment_t1_s.tolist() == b.segment_t1_s.tolist()
    assert b.feed_override.changes == 0 and not b.pauses


def test_gaps_and_unavailable_values():
    events = run_events([(1.0, 5), (2.0, "UNAVAILABLE"), (3.0, 6)], end_s=100.0,  # a long silence after line 6
                        extra=[(0.2, "Feed_Override", 80), (1.5, "Feed_Override", "UNAVAILABLE"),
                               (50.0, "Unknown_Item", "x")])
    log = parse_shdr(shdr_text(events), "g.shdr")
    (run,) = find_runs(log)
    assert run.segment_line.tolist() == [0, 5, LINE_UNKNOWN, 6]
    assert run.unattributed_s == pytest.approx(1.0)
    assert run.line_seconds(6)[6] == pytest.approx(97.0)  # the last value holds across the gap
    assert run.line_seconds(6).sum() + run.unattributed_s == pytest.approx(run.total_s)
    # UNAVAILABLE keeps the override: 100 % (assumed) until 0.2 s, then 80 % to the end
    assert run.feed_override.percent.tolist() == [100.0, 80.0]
    assert log.unknown_items == {"Unknown_Item": 1}


def test_override_history_carried_in_and_its_time_weighted_mean():
    events = [(-5.0, "Feed_Override", 50)] + run_events(
        [(1.0, 3)], end_s=10.0, extra=[(2.0, "Feed_Override", 0), (4.0, "Feed_Override", 100),
                                       (6.0, "Rapid_Override", 25)])
    (run,) = runs_of(events)
    fo = run.feed_override
    assert not fo.assumed_start and fo.t_s.tolist() == [0.0, 2.0, 4.0] and fo.percent.tolist() == [50, 0, 100]
    assert fo.changes == 2
    # ∫ over [1, 5]: 50·1 + 0·2 + 100·1 = 150 %·s over 4 s
    assert fo.mean(np.array([1.0]), np.array([5.0])) == pytest.approx([37.5])
    assert fo.mean(np.array([3.0]), np.array([3.0])) == pytest.approx([0.0])  # empty interval: the value there
    assert fo.at(np.array([-1.0, 0.0, 2.0, 9.0])).tolist() == [50, 50, 0, 100]
    assert run.rapid_override.assumed_start and run.rapid_override.percent.tolist() == [100, 25]


def test_a_run_cut_short_is_reported_not_complete():
    (ended,) = runs_of(run_events([(1.0, 4)], end_s=3.0)[:-1] + [(3.0, "Feed_Rate", 1.0)])
    assert not ended.complete and "log ends" in ended.end_reason and ended.total_s == pytest.approx(3.0)
    (reset,) = runs_of([(0.0, "Program_Status", "ACTIVE"), (1.0, "Block_Number", 4),
                        (2.0, "Program_Status", "STOPPED"), (2.5, "Program_Status", "READY")])
    assert not reset.complete and reset.end_reason.startswith("STOPPED") and reset.total_s == pytest.approx(2.0)


def test_pauses_inside_a_run_count_in_its_time():
    events = run_events([(1.0, 4)], end_s=10.0, extra=[(2.0, "Program_Status", "FEED_HOLD"),
                                                       (5.0, "Program_Status", "ACTIVE")])
    (run,) = runs_of(events)
    assert run.complete and run.total_s == pytest.approx(10.0)
    assert run.pauses == ((pytest.approx(2.0), pytest.approx(5.0), "FEED_HOLD"),)


def test_two_runs_in_one_log_each_from_line_0_overrides_carried():
    first = run_events([(1.0, 4), (2.0, 9)], end_s=3.0, extra=[(2.5, "Feed_Override", 70)])
    second = run_events([(11.0, 4)], end_s=15.0, start_s=10.0)
    runs = runs_of(first + second)
    assert [r.index for r in runs] == [1, 2] and all(r.complete for r in runs)
    assert runs[1].segment_line.tolist() == [0, 4]  # line 9 of the first run is not carried in
    assert runs[1].segment_t0_s.tolist() == pytest.approx([0.0, 1.0])
    assert runs[1].feed_override.percent.tolist() == [70.0] and not runs[1].feed_override.assumed_start
    assert runs[1].total_s == pytest.approx(5.0)


def test_two_values_at_one_timestamp_the_later_holds():
    (run,) = runs_of(run_events([(1.0, 4), (1.0, 5), (2.0, 6)], end_s=3.0))
    assert run.segment_line.tolist() == [0, 5, 6]
    (run,) = runs_of(run_events([(0.0, 4), (1.0, 5)], end_s=3.0))  # a block at the ACTIVE instant
    assert run.segment_line.tolist() == [4, 5]


def test_several_pairs_on_one_line_and_trailing_fields():
    text = (f"{stamp(0)}|Program_Status|ACTIVE|Block_Number|3\n"
            f"{stamp(1)}|Block_Number|4|Feed_Rate|7.5|message\n"
            f"{stamp(2)}|Program_Status|PROGRAM_COMPLETED\n")
    (run,) = find_runs(parse_shdr(text))
    assert run.segment_line.tolist() == [3, 4] and run.feed_rate_mm_s.tolist() == [7.5]


def test_no_active_is_an_error_naming_the_file():
    with pytest.raises(LogError, match=r"^x\.shdr: no Program_Status ACTIVE"):
        runs_of([(0.0, "Program_Status", "READY"), (1.0, "Block_Number", 3)], "x.shdr")
    with pytest.raises(LogError, match="no Program_Status observation"):
        runs_of([(0.0, "Block_Number", 3)], "x.shdr")


def test_block_numbers_beyond_the_program_are_refused_at_their_log_line():
    (run,) = runs_of(run_events([(1.0, 4), (2.0, 40)], end_s=3.0), "y.shdr")
    check_program_lines(run, 40, "p.nc")
    with pytest.raises(LogError, match=r"^y\.shdr:3: Block_Number 40 is beyond the 39 lines of p\.nc"):
        check_program_lines(run, 39, "p.nc")


@pytest.mark.parametrize("line, message", [
    ("|Block_Number|abc", "Block_Number value 'abc' is not a number"),
    ("|Block_Number|4.5", "Block_Number value .4.5. is not a line number"),
    ("|Feed_Override|nan", "Feed_Override value .nan. is not a finite number"),
])
def test_malformed_values_of_known_items_are_refused_with_their_line(line, message):
    text = shdr_text(run_events([(1.0, 4)], end_s=3.0)).splitlines()
    text.insert(2, stamp(1.5) + line)
    with pytest.raises(LogError, match=rf"^z\.shdr:3: {message}"):
        parse_shdr("\n".join(text), "z.shdr")


def test_time_going_back_is_refused():
    text = shdr_text([(2.0, "Program_Status", "ACTIVE"), (1.0, "Block_Number", 3)])
    with pytest.raises(LogError, match=r"^b\.shdr:2: timestamp .* earlier than the one on line 1"):
        parse_shdr(text, "b.shdr")


def test_garbage_and_blank_lines_are_skipped_and_counted():
    clean = shdr_text(run_events([(1.0, 4), (2.0, 5)], end_s=3.0)).splitlines()
    dirty = clean[:2] + ["", "* PING", "garbage without pipes", "not-a-time|Block_Number|99", "   "] + clean[2:]
    log = parse_shdr("\n".join(dirty), "d.shdr")
    assert log.skipped == 3 and log.skipped_first == (4, 5, 6) and log.blank == 2
    (run,) = find_runs(log)
    assert run.segment_line.tolist() == [0, 4, 5] and run.skipped_lines == 3


def test_files_missing_or_a_directory(tmp_path):
    with pytest.raises(LogError, match="no such log file"):
        read_shdr(tmp_path / "none.txt")
    with pytest.raises(LogError, match="is a directory"):
        read_shdr(tmp_path)
    p = tmp_path / "l.txt"
    p.write_bytes(shdr_text(run_events([(1.0, 4)], end_s=2.0)).encode() + b"\xff junk\n")  # not UTF-8
    log, runs = read_runs(p)
    assert log.skipped == 1 and runs[0].complete
    assert looks_like_shdr(p)
    prog = tmp_path / "p.nc"
    prog.write_text("%\nO0001\nG0 X1\n")
    assert not looks_like_shdr(prog) and not looks_like_shdr(tmp_path / "none.txt")


@needs_nist
@pytest.mark.parametrize("name", sorted(p.name for p in NIST.glob("*.shdr.txt")) if NIST.is_dir() else [])
def test_nist_logs_against_an_independent_reading(name):
    """Totals and time per line of the real logs against a plain reading of the same text."""
    text = (NIST / name).read_text()
    rows = [line.split("|") for line in text.splitlines()]

    def t(s):
        return dt.datetime.fromisoformat(s[:26]).replace(tzinfo=dt.timezone.utc).timestamp()

    start = next(t(r[0]) for r in rows if r[1] == "Program_Status" and r[2] == "ACTIVE")
    end = next(t(r[0]) for r in rows if r[1] == "Program_Status" and r[2] == "PROGRAM_COMPLETED")
    changes, current = [], None
    for r in rows:
        if r[1] == "Block_Number" and start <= t(r[0]) < end and int(r[2]) != current:
            current = int(r[2])
            changes.append((t(r[0]), current))
    per_line: dict[int, float] = {}
    bounds = [start] + [c[0] for c in changes] + [end]
    for k, line in enumerate([0] + [c[1] for c in changes]):
        per_line[line] = per_line.get(line, 0.0) + bounds[k + 1] - bounds[k]
    _, (run,) = read_runs(NIST / name)
    assert run.complete and run.total_s == pytest.approx(end - start, abs=1e-6)
    sec = run.line_seconds(run.max_line)
    assert {k: v for k, v in enumerate(sec) if v > 0} == pytest.approx(
        {k: v for k, v in per_line.items() if v > 0}, abs=1e-6)
