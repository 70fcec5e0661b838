"""MTConnect SHDR logs -> observations per item -> measured runs of a program.

The SHDR ("pipe") format has one observation per line, ``timestamp|item|value`` (a line may carry
several ``|item|value`` pairs after its timestamp); the timestamp is ISO 8601 UTC, e.g.
``2017-02-08T10:11:11.0781250Z``.  The items read here are those of the Hurco adapter of the NIST
SMS test bed (``../shared/validation/nist/README.md``):

=====================  ======================================================================
``Program_Status``     ``ACTIVE`` ... ``PROGRAM_COMPLETED`` (MTConnect EXECUTION values)
``Block_Number``       1-based line of the .NC file of the block being executed
``Feed_Rate``          actual path feed, mm/s (the MTConnect unit)
``Feed_Override``      feed override, % (reported only when it changes)
``Rapid_Override``     rapid override, % (reported only when it changes)
``Program_Name*``      the program's name on the controller (kept for information)
=====================  ======================================================================

Every other item is counted by name and otherwise ignored.

What is tolerated, skipped or refused (:class:`LogError` names ``file:line``):

* blank lines are skipped; lines that are not SHDR observations at all (no ``|``, or a first
  field that is not a timestamp: noise on the link, a truncated line, a protocol line such as
  ``* PING``) are **skipped and counted** (``ShdrLog.skipped``, the first line numbers kept for
  the message): such a line cannot be an observation, so dropping it loses nothing;
* a trailing lone field after the pairs (MTConnect messages and conditions carry extra fields)
  is ignored;
* ``UNAVAILABLE`` (MTConnect's "value unknown") is a gap in that item;
* repeated values (the same value observed again) change nothing;
* gaps in time (no observation for a while) are not an error: the last value holds;
* **refused**: an observation of a known item whose value is malformed (``Block_Number|abc``), and
  a timestamp earlier than the line before: both are real observations that would be misread, so
  the measured times would be wrong without a word.

A **run** is the time from ``Program_Status`` = ``ACTIVE`` to ``PROGRAM_COMPLETED``.  While a run is
open, ``FEED_HOLD``, ``INTERRUPTED``, ``OPTIONAL_STOP``, ``PROGRAM_STOPPED``, ``WAIT`` (and any
other status) are pauses inside it (recorded; the time counts), ``ACTIVE`` resumes it, and
``READY`` / ``STOPPED`` (a reset) or the end of the log end it **cut short**
(``MeasuredRun.complete`` is False): such a run is reported, never used as a measurement.

Time per block: the ``Block_Number`` observations split the run into segments, each attributed
to the line it shows, from its observation to the next change (the time between consecutive
changes); before the first ``Block_Number`` of the run the line is 0 ("program start"); while
the value is ``UNAVAILABLE`` it is −1 (unattributed).  Observations are sampled (about every
0.15–0.2 s on the Hurco), so a short block may never be shown: its time is in the segment of
the line shown before it.
"""

from __future__ import annotations

import calendar
import datetime as _dt
import math
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controller.errors import CncError

STATUS = "Program_Status"
BLOCK = "Block_Number"
FEED_RATE = "Feed_Rate"
FEED_OVERRIDE = "Feed_Override"
RAPID_OVERRIDE = "Rapid_Override"
PROGRAM_NAMES = ("Program_Name", "Program_Name_Editing")
#: Items read as numbers (value must be a finite number or UNAVAILABLE).
NUMERIC_ITEMS = (BLOCK, FEED_RATE, FEED_OVERRIDE, RAPID_OVERRIDE)
#: Items read as text.
TEXT_ITEMS = (STATUS, *PROGRAM_NAMES)
UNAVAILABLE = "UNAVAILABLE"

RUN_START = "ACTIVE"
RUN_END = "PROGRAM_COMPLETED"
#: Statuses that end an open run without completing it (a reset).
RUN_RESET = ("READY", "STOPPED")
#: Line code of the time before the run's first Block_Number observation.
LINE_START = 0
#: Line code of the time while Block_Number is UNAVAILABLE.
LINE_UNKNOWN = -1
#: The override in effect when the log says nothing before the run (the panel's 100 %).
DEFAULT_OVERRIDE_PCT = 100.0
#: Line numbers of skipped lines kept for messages.
KEEP_SKIPPED = 5

_TIMESTAMP = re.compile(
    r"(\d{4})-(\d\d)-(\d\d)[T ](\d\d):(\d\d):(\d\d(?:\.\d*)?)\s*(Z|[+-]\d\d:?\d\d)?\Z",
    re.IGNORECASE | re.ASCII)
_SECONDS = re.compile(r"\d\d(?:\.\d*)?\Z", re.ASCII)


class LogError(CncError):
    """A log that cannot be used as a measurement: ``file:line: message`` (or ``file: message``)."""

    def __init__(self, file: str, message: str, line: int | None = None):
        self.file, self.line, self.message = file, line, message
        super().__init__(f"{file}:{line}: {message}" if line is not None else f"{file}: {message}")

    def render(self) -> str:
        return f"{self}"


def parse_timestamp(text: str) -> float | None:
    """ISO 8601 timestamp -> seconds since 1970-01-01 UTC (float), None if ``text`` is not one.

    ``Z`` or a ``±hh:mm`` offset; no zone means UTC (as SHDR adapters write).  Fractions of any
    length (the Hurco writes 7 digits, 1/64 s steps).
    """
    m = _TIMESTAMP.match(text.strip())
    if m is None:
        return None
    year, month, day, hour, minute = (int(m.group(i)) for i in range(1, 6))
    second = float(m.group(6))
    try:
        _dt.date(year, month, day)
    except ValueError:
        return None
    if not (hour < 24 and minute < 60 and second < 61):
        return None
    whole = calendar.timegm((year, month, day, hour, minute, 0, 0, 0, 0))
    zone = m.group(7)
    offset = 0
    if zone and zone.upper() != "Z":
        sign = -1 if zone[0] == "-" else 1
        digits = zone[1:].replace(":", "")
        offset = sign * (int(digits[:2]) * 3600 + int(digits[2:]) * 60)
    return whole + second - offset


@dataclass(frozen=True, slots=True, eq=False)
class ItemSeries:
    """The observations of one item, in log order.

    t_s : (N,) seconds since 1970 UTC;  log_line : (N,) 1-based line in the log file;
    value : (N,) float (NaN = UNAVAILABLE) for numeric items, or a tuple of N strings.
    """

    t_s: np.ndarray
    value: np.ndarray | tuple[str, ...]
    log_line: np.ndarray


@dataclass(frozen=True, slots=True, eq=False)
class ShdrLog:
    """A parsed log: the known items' observations and what was skipped or ignored."""

    file: str
    lines: int
    items: dict[str, ItemSeries]
    unknown_items: dict[str, int]
    skipped: int = 0
    skipped_first: tuple[int, ...] = ()
    blank: int = 0

    def series(self, item: str) -> ItemSeries:
        """The item's observations (empty when the log has none)."""
        empty = ItemSeries(np.zeros(0), np.zeros(0) if item in NUMERIC_ITEMS else (), np.zeros(0, np.int64))
        return self.items.get(item, empty)


def _number(file: str, line_no: int, item: str, text: str) -> float:
    if text.strip().upper() == UNAVAILABLE:
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise LogError(file, f"{item} value {text.strip()!r} is not a number", line_no) from None
    if not math.isfinite(value):
        raise LogError(file, f"{item} value {text.strip()!r} is not a finite number", line_no)
    if item == BLOCK and (value != int(value) or value < 0):
        raise LogError(file, f"{item} value {text.strip()!r} is not a line number (a whole number ≥ 0)", line_no)
    return value


def parse_shdr(text: str, file: str = "<log>") -> ShdrLog:
    """Parse SHDR text (see the module docstring for what is skipped and what is refused).

    Raises
    ------
    LogError
        A malformed value of a known item, or a timestamp going back in time (``file:line``).
    """
    cols: dict[str, tuple[list, list, list]] = {}
    unknown: Counter = Counter()
    skipped, blank, first_skipped = 0, 0, []
    last_t, last_line = -math.inf, 0
    minute_cache: dict[str, float] = {}
    lines = text.splitlines()
    for line_no, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            blank += 1
            continue
        fields = line.split("|")
        t = None
        if len(fields) >= 3:
            stamp = fields[0]
            # most stamps share their minute with the line before: the calendar work is done once
            head = stamp[:16]
            base = minute_cache.get(head)
            if base is not None and len(stamp) > 17 and stamp[16] == ":" and stamp.endswith("Z") \
                    and _SECONDS.match(stamp, 17, len(stamp) - 1):
                sec = float(stamp[17:-1])
                t = base + sec if sec < 61.0 else None
            else:
                t = parse_timestamp(stamp)
                if t is not None and len(stamp) > 17 and stamp.endswith("Z"):
                    minute_cache[head] = parse_timestamp(head + ":00Z") or t
        if t is None:
            skipped += 1
            if len(first_skipped) < KEEP_SKIPPED:
                first_skipped.append(line_no)
            continue
        if t < last_t:
            raise LogError(file, f"timestamp {fields[0]} is earlier than the one on line {last_line}: "
                                 "the log is not in time order", line_no)
        last_t, last_line = t, line_no
        for k in range(1, len(fields) - 1, 2):
            item, value = fields[k].strip(), fields[k + 1]
            if item in NUMERIC_ITEMS:
                parsed: float | str = _number(file, line_no, item, value)
            elif item in TEXT_ITEMS:
                parsed = value.strip()
            else:
                unknown[item] += 1
                continue
            ts, vs, ls = cols.setdefault(item, ([], [], []))
            ts.append(t)
            vs.append(parsed)
            ls.append(line_no)
    items = {}
    for item, (ts, vs, ls) in cols.items():
        values = np.array(vs, dtype=float) if item in NUMERIC_ITEMS else tuple(vs)
        items[item] = ItemSeries(np.array(ts, dtype=float), values, np.array(ls, dtype=np.int64))
    return ShdrLog(file, len(lines), items, dict(unknown), skipped, tuple(first_skipped), blank)


def read_shdr(path: str | Path) -> ShdrLog:
    """Read an SHDR log file (UTF-8, Latin-1 fallback); see :func:`parse_shdr`.

    Raises
    ------
    LogError
        Missing or unreadable file, or what :func:`parse_shdr` refuses.
    """
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise LogError(name, "no such log file") from None
    except IsADirectoryError:
        raise LogError(name, "is a directory, not a log file") from None
    except OSError as exc:
        raise LogError(name, f"cannot read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return parse_shdr(text, name)


def looks_like_shdr(path: str | Path, probe_bytes: int = 4096) -> bool:
    """True if the file's first non-blank line is an SHDR observation (``timestamp|…``): tells a
    log from an NC program on a command line (an NC line never starts with a timestamp)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(probe_bytes).decode("latin-1")
    except OSError:
        return False
    for line in head.splitlines():
        if line.strip():
            return "|" in line and parse_timestamp(line.split("|", 1)[0]) is not None
    return False


# --------------------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class OverrideHistory:
    """An override as a step function of the run's time: ``percent[k]`` from ``t_s[k]`` on.

    t_s : (K,) s from the run's start, ``t_s[0] = 0`` (the value in effect at the start);
    percent : (K,) %.  ``assumed_start`` is True when the log said nothing before the run and
    the start value is :data:`DEFAULT_OVERRIDE_PCT`.
    """

    t_s: np.ndarray
    percent: np.ndarray
    assumed_start: bool = False

    @property
    def changes(self) -> int:
        """How many times the value changes during the run."""
        return int(np.count_nonzero(np.diff(self.percent)))

    @property
    def constant(self) -> bool:
        return self.changes == 0

    def at(self, t_s: np.ndarray) -> np.ndarray:
        """The value in effect at times ``t_s`` (s from the start), %."""
        k = np.searchsorted(self.t_s, np.asarray(t_s, dtype=float), side="right") - 1
        return self.percent[np.clip(k, 0, self.percent.size - 1)]

    def integral(self, t_s: np.ndarray) -> np.ndarray:
        """∫₀ᵗ percent dt at times ``t_s`` (s from the start), %·s (exact: the function is a step)."""
        t = np.asarray(t_s, dtype=float)
        knots = np.concatenate([[0.0], np.cumsum(np.diff(self.t_s) * self.percent[:-1])])
        k = np.clip(np.searchsorted(self.t_s, t, side="right") - 1, 0, self.t_s.size - 1)
        return knots[k] + (t - self.t_s[k]) * self.percent[k]

    def mean(self, t0_s: np.ndarray, t1_s: np.ndarray) -> np.ndarray:
        """Time-weighted mean over each interval [t0, t1] (the value at t0 for an empty one), %."""
        t0, t1 = np.asarray(t0_s, dtype=float), np.asarray(t1_s, dtype=float)
        width = t1 - t0
        safe = np.where(width > 0, width, 1.0)
        return np.where(width > 0, (self.integral(t1) - self.integral(t0)) / safe, self.at(t0))


@dataclass(frozen=True, slots=True, eq=False)
class MeasuredRun:
    """One run of a program as the log recorded it (times in s from the run's start).

    Attributes
    ----------
    log : str
        The log file.
    index : int
        1-based number of the run in its log.
    start_epoch_s, end_epoch_s : float
        ACTIVE and PROGRAM_COMPLETED (or where the run was cut short), s since 1970 UTC.
    complete : bool
        False when the run was cut short (``end_reason`` says how).
    segment_line, segment_t0_s, segment_t1_s, segment_log_line : ndarray, shape (S,)
        The time split by the Block_Number observations: NC line (0 program start, −1 unknown),
        start and end (s), and the log line of the observation that opened the segment.
    pauses : tuple of (t0_s, t1_s, status)
        Intervals of the run with a status other than ACTIVE (the time counts in the run).
    feed_override, rapid_override : OverrideHistory
    feed_rate_t_s, feed_rate_mm_s : ndarray, shape (F,)
        The ``Feed_Rate`` samples of the run (UNAVAILABLE dropped).
    program_name : str
        The controller's program name if the log gives it, else "".
    sample_period_s : float
        Median time between consecutive observation lines of the run: how finely the log resolves
        a block's start and end.
    """

    log: str
    index: int
    start_epoch_s: float
    end_epoch_s: float
    complete: bool
    end_reason: str
    start_log_line: int
    segment_line: np.ndarray
    segment_t0_s: np.ndarray
    segment_t1_s: np.ndarray
    segment_log_line: np.ndarray
    pauses: tuple[tuple[float, float, str], ...]
    feed_override: OverrideHistory
    rapid_override: OverrideHistory
    feed_rate_t_s: np.ndarray
    feed_rate_mm_s: np.ndarray
    program_name: str = ""
    sample_period_s: float = math.nan
    skipped_lines: int = field(default=0)

    @property
    def total_s(self) -> float:
        """ACTIVE -> PROGRAM_COMPLETED (or the cut), s."""
        return self.end_epoch_s - self.start_epoch_s

    @property
    def label(self) -> str:
        """``file#index`` (the index only when the log holds several runs it is needed, kept always)."""
        return f"{Path(self.log).name}#{self.index}"

    @property
    def start_utc(self) -> str:
        """The run's start as ISO 8601 UTC (0.1 ms)."""
        return utc_text(self.start_epoch_s)

    @property
    def max_line(self) -> int:
        return int(self.segment_line.max()) if self.segment_line.size else 0

    def line_seconds(self, n_lines: int) -> np.ndarray:
        """Measured time per line, (n_lines + 1,) s: index 0 = program start; unknown (−1) left out."""
        keep = self.segment_line >= 0
        return np.bincount(self.segment_line[keep], weights=(self.segment_t1_s - self.segment_t0_s)[keep],
                           minlength=n_lines + 1)[: n_lines + 1]

    @property
    def unattributed_s(self) -> float:
        """Time while Block_Number was UNAVAILABLE, s."""
        unknown = self.segment_line == LINE_UNKNOWN
        return float(np.sum(self.segment_t1_s[unknown] - self.segment_t0_s[unknown]))


def utc_text(epoch_s: float) -> str:
    """Seconds since 1970 UTC as ISO 8601 (``2017-02-08T10:11:11.0781Z``, 0.1 ms)."""
    stamp = _dt.datetime.fromtimestamp(round(epoch_s, 4), _dt.timezone.utc)
    return stamp.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-2] + "Z"


def _history(log: ShdrLog, item: str, start: float, end: float) -> OverrideHistory:
    """The override's step function over [start, end] (UNAVAILABLE keeps the previous value)."""
    obs = log.series(item)
    t, v = obs.t_s, np.asarray(obs.value, dtype=float)
    ok = ~np.isnan(v)
    t, v = t[ok], v[ok]
    before = np.flatnonzero(t <= start)
    assumed = before.size == 0
    first = DEFAULT_OVERRIDE_PCT if assumed else float(v[before[-1]])
    inside = (t > start) & (t < end)
    times = np.concatenate([[0.0], t[inside] - start])
    values = np.concatenate([[first], v[inside]])
    keep = np.concatenate([[True], np.diff(values) != 0])  # repeated values change nothing
    return OverrideHistory(times[keep], values[keep], assumed)


def _segments(log: ShdrLog, start: float, end: float):
    obs = log.series(BLOCK)
    t, v, where = obs.t_s, np.asarray(obs.value, dtype=float), obs.log_line
    inside = (t >= start) & (t < end)
    t, v, where = t[inside], v[inside], where[inside]
    lines = np.where(np.isnan(v), LINE_UNKNOWN, np.nan_to_num(v, nan=-1.0)).astype(np.int64)
    seg_line, seg_t0, seg_where = [LINE_START], [0.0], [0]
    for ti, li, wi in zip(t.tolist(), lines.tolist(), where.tolist()):
        if li == seg_line[-1]:
            continue  # a repeated value
        if ti - start == seg_t0[-1]:  # two values at one timestamp: the later one holds
            seg_line[-1], seg_where[-1] = li, wi
            if len(seg_line) > 1 and seg_line[-2] == li:
                seg_line.pop(), seg_t0.pop(), seg_where.pop()
            continue
        seg_line.append(li)
        seg_t0.append(ti - start)
        seg_where.append(wi)
    t0 = np.array(seg_t0)
    t1 = np.append(t0[1:], end - start)
    return np.array(seg_line, dtype=np.int64), t0, t1, np.array(seg_where, dtype=np.int64)


def _sample_period(log: ShdrLog, start: float, end: float) -> float:
    stamps = np.unique(np.concatenate([s.t_s[(s.t_s >= start) & (s.t_s <= end)] for s in log.items.values()]
                                      or [np.zeros(0)]))
    return float(np.median(np.diff(stamps))) if stamps.size > 1 else math.nan


def find_runs(log: ShdrLog) -> tuple[MeasuredRun, ...]:
    """Every run in the log (complete or cut short), in time order.

    Raises
    ------
    LogError
        The log has no ``Program_Status`` ``ACTIVE``: it records no program run.
    """
    status = log.series(STATUS)
    names = [(t, v) for item in PROGRAM_NAMES for t, v in zip(log.series(item).t_s, log.series(item).value)]
    spans: list[tuple[float, float, bool, str, int, list]] = []
    open_at: float | None = None
    open_line = 0
    pauses: list = []
    paused: tuple[float, str] | None = None
    for t, value, where in zip(status.t_s.tolist(), status.value, status.log_line.tolist()):
        value = value.upper()
        if open_at is None:
            if value == RUN_START:
                open_at, open_line, pauses, paused = t, where, [], None
            continue
        if value == RUN_START:
            if paused is not None:
                pauses.append((paused[0] - open_at, t - open_at, paused[1]))
                paused = None
            continue  # a repeated ACTIVE
        if value == RUN_END or value in RUN_RESET:
            if paused is not None:
                pauses.append((paused[0] - open_at, t - open_at, paused[1]))
            reason = RUN_END if value == RUN_END else f"{value} at log line {where} (reset before the end)"
            spans.append((open_at, t, value == RUN_END, reason, open_line, pauses))
            open_at, paused = None, None
            continue
        if paused is None:
            paused = (t, value)
    if open_at is not None:
        end = float(max((s.t_s[-1] for s in log.items.values() if s.t_s.size), default=open_at))
        if paused is not None:
            pauses.append((paused[0] - open_at, end - open_at, paused[1]))
        spans.append((open_at, end, False, "the log ends during the run", open_line, pauses))
    if not spans:
        what = "no Program_Status observation" if not status.t_s.size else "no Program_Status ACTIVE"
        raise LogError(log.file, f"{what}: the log records no run of a program")
    runs = []
    for index, (start, end, complete, reason, where, run_pauses) in enumerate(spans, start=1):
        seg = _segments(log, start, end)
        fr = log.series(FEED_RATE)
        sel = (fr.t_s >= start) & (fr.t_s <= end) & ~np.isnan(np.asarray(fr.value, dtype=float))
        name = next((v for t, v in sorted(names, key=lambda p: p[0], reverse=True) if t <= end), "")
        runs.append(MeasuredRun(
            log=log.file, index=index, start_epoch_s=start, end_epoch_s=end, complete=complete, end_reason=reason,
            start_log_line=where, segment_line=seg[0], segment_t0_s=seg[1], segment_t1_s=seg[2],
            segment_log_line=seg[3], pauses=tuple(run_pauses),
            feed_override=_history(log, FEED_OVERRIDE, start, end),
            rapid_override=_history(log, RAPID_OVERRIDE, start, end),
            feed_rate_t_s=fr.t_s[sel] - start, feed_rate_mm_s=np.asarray(fr.value, dtype=float)[sel],
            program_name=name, sample_period_s=_sample_period(log, start, end), skipped_lines=log.skipped))
    return tuple(runs)


def check_program_lines(run: MeasuredRun, n_lines: int, program: str) -> None:
    """Refuse a run whose Block_Number goes beyond the program's ``n_lines`` lines (another program's log).

    Raises
    ------
    LogError
        At the log line of the first such observation.
    """
    beyond = np.flatnonzero(run.segment_line > n_lines)
    if beyond.size:
        k = int(beyond[0])
        raise LogError(run.log, f"Block_Number {int(run.segment_line[k])} is beyond the {n_lines} lines of "
                                f"{program}: the log is not of this program", int(run.segment_log_line[k]))


def read_runs(path: str | Path) -> tuple[ShdrLog, tuple[MeasuredRun, ...]]:
    """:func:`read_shdr` then :func:`find_runs`."""
    log = read_shdr(path)
    return log, find_runs(log)
