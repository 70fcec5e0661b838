"""``vcnc simulate --blocks FILE``: where the cycle time goes, one row per NC line.

Columns of the CSV (feeds in mm/min, like the NC program's F and every table and figure of
``vcnc``; times in s; lengths in mm):

``line``              NC line of the program file (0: before the first block, if it takes time);
``category``          what the line is (:func:`controller.validation.lines.line_categories`:
                      feed, rapid, tool_change, spindle, dwell, other);
``start_s``           when the run first reaches the line: the first IPO cycle that counts for it,
                      wholly or in part (where the line starts inside a cycle, the instant the
                      set-point's arc length s crosses the line's first point, linear within
                      the cycle, as :class:`~controller.validation.lines.LineTimer` splits it);
                      a single cycle at rest that the next line takes over without moving (the
                      first set-point before a hold) does not count as the start;
``duration_s``        the run's time on the line, every pass of a loop summed
                      (:class:`~controller.validation.lines.LineTimer`: the lines add up to the
                      cycle time less its rounding to a whole IPO cycle, < 1 cycle);
``length_mm``         the path length of the line, every pass summed (the feed plan's line table);
``feed_prog_mm_min``  the programmed feed × override (a G0 line: the rapid rate), the largest
                      on the line (``vcnc`` shows feeds in mm/min everywhere, metrics.json in mm/s);
``feed_mean_mm_min``  ``length_mm / duration_s`` (holds on the line, e.g. a spindle run-up
                      waiting on its first feed move, count in the duration);
``feed_min_mm_min``   the lowest planned feed on the line (the plan's speed at its planner
                      samples, :func:`controller.analysis.run_report.plan_time_at`; the
                      set-points sample that plan every IPO cycle);
``binding_limit``     what holds the feed below ``SLOW_FEED_RATIO`` × the programmed feed on the
                      line: the limit with the largest time on the line's slow samples, named
                      and found as in the slowest zones
                      (:func:`controller.analysis.run_report.binding_sample`), with its axis;
                      ``none`` where the line never drops below that ratio.

Lines that take no time and do not move (comments, modal settings) are left out.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from controller.analysis.run_report import SLOW_FEED_RATIO, binding_sample, plan_time_at
from controller.analysis.tables import write_csv
from controller.io import atomic_write_text
from controller.planner.types import LimitReason
from controller.units import S_PER_MIN
from controller.validation.lines import LineTimer, file_lines, line_categories

COLUMNS = ("line", "category", "start_s", "duration_s", "length_mm", "feed_prog_mm_min", "feed_mean_mm_min",
           "feed_min_mm_min", "binding_limit")


class BlockTimes:
    """``on_chunk`` hook of :func:`controller.simulate.simulate`: the per-line times (a
    :class:`~controller.validation.lines.LineTimer`) and where each line starts.

    Memory: one record per line change (like the timer), whatever the run's length.
    """

    def __init__(self) -> None:
        self.timer = LineTimer()
        self._last: tuple[float, float, int] | None = None
        self._changes: list[np.ndarray] = []  # (t, s, line) before and after, per change

    def __call__(self, rows, actual_mm=None) -> None:
        self.timer(rows, actual_mm)
        t, s, line = (np.asarray(rows.t_s, dtype=float), np.asarray(rows.s_mm, dtype=float),
                      np.asarray(rows.line, dtype=np.int64))
        if t.size == 0:
            return
        if self._last is None:  # the first row: its line starts there
            self._changes.append(np.array([[t[0], s[0], line[0], t[0], s[0], line[0]]]))
        else:
            t0, s0, l0 = self._last
            t, s, line = np.concatenate([[t0], t]), np.concatenate([[s0], s]), np.concatenate([[l0], line])
        change = np.flatnonzero(line[1:] != line[:-1])
        if change.size:
            self._changes.append(np.column_stack([t[change], s[change], line[change], t[change + 1],
                                                  s[change + 1], line[change + 1]]))
        self._last = (float(t[-1]), float(s[-1]), int(line[-1]))

    def start_s(self, plan, n_lines: int) -> np.ndarray:
        """When each line is first reached, s, shape (n_lines + 1,) (NaN: never); see the module
        docstring."""
        start = np.full(n_lines + 1, np.inf)
        if not self._changes:
            return np.full(n_lines + 1, np.nan)
        ch = np.concatenate(self._changes)
        t0, s0, t1, s1 = ch[:, 0], ch[:, 1], ch[:, 3], ch[:, 4]
        before, after = ch[:, 2].astype(np.int64), ch[:, 5].astype(np.int64)
        # the first row that carries the line, unless it is a lone row at rest that the next
        # change leaves without moving (row 0 of a program whose first line is a tool change:
        # the set-point at rest stands one cycle for the first motion line, then the hold's rows)
        lone = np.zeros(after.size, dtype=bool)
        lone[:-1] = (t0[1:] == t1[:-1]) & (s1[1:] == s0[1:])
        keep = (after >= 0) & (after <= n_lines) & ~lone
        np.minimum.at(start, after[keep], t1[keep])
        starts = np.asarray(plan.line_start_s_mm, dtype=float)
        table = np.asarray(plan.line_no, dtype=np.int64)
        # a cycle that crosses line boundaries from the line of its first row to the line of its
        # last (the cycles LineTimer splits; not the arrival at a hold, whose row has the hold's line)
        i0 = np.searchsorted(starts, s0, side="right")  # line boundaries in (s0, s1]
        i1 = np.searchsorted(starts, s1, side="right")
        split = (s1 > s0) & (i1 > i0) & (i0 >= 1)
        split[split] &= (table[i0[split] - 1] == before[split]) & (table[i1[split] - 1] == after[split])
        moving = np.flatnonzero(split)
        i0, i1 = i0[moving], i1[moving]
        count = i1 - i0
        if count.sum():
            rec = np.repeat(moving, count)
            j = np.repeat(i0 - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
            at = t0[rec] + (starts[j] - s0[rec]) / (s1[rec] - s0[rec]) * (t1[rec] - t0[rec])
            ok = (table[j] >= 0) & (table[j] <= n_lines)
            np.minimum.at(start, table[j][ok], at[ok])
        return np.where(np.isfinite(start), start, np.nan)


def block_rows(result, times: BlockTimes) -> list[dict]:
    """The rows of the table (see the module docstring) of a run ``result``
    (:class:`controller.simulate.SimulationResult`) whose chunks went through ``times``."""
    plan, samples = result.plan, result.samples
    text = file_lines(result.program.file)
    n = len(text)
    seconds = times.timer.seconds(plan, n)
    start = times.start_s(plan, n)
    categories = line_categories(result.program, text).names()
    # length per line: the plan's line table (every pass of a loop is its own stretch of path)
    table = np.asarray(plan.line_no, dtype=np.int64)
    bounds = np.append(np.asarray(plan.line_start_s_mm, dtype=float), plan.length_mm)
    inside = (table >= 0) & (table <= n)
    length = np.bincount(table[inside], weights=np.diff(bounds)[inside], minlength=n + 1)[: n + 1]
    # programmed and planned feed, binding limit: the planner samples (the slowest zones' grid)
    # the programmed feed inside each stretch of the line table (a sample on a block boundary
    # carries the lower feed of its two sides, or the rapid rate: PathSamples.feed_mm_s)
    ctl, path = result.machine.controller, result.path
    mid = 0.5 * (bounds[:-1] + bounds[1:])
    stretch_feed = np.where(path.rapid_at(mid, sorted_input=True), ctl.rapid_feed_mm_s,
                            path.feed_at(mid, sorted_input=True) * ctl.feed_override)
    feed_prog = np.full(n + 1, -np.inf)
    np.maximum.at(feed_prog, table[inside], stretch_feed[inside])
    line = np.asarray(samples.line, dtype=np.int64)
    on = (line >= 0) & (line <= n)
    prog = np.asarray(samples.feed_mm_s, dtype=float)
    t, v = plan_time_at(plan, plan.limit.s_mm)
    feed_min = np.full(n + 1, np.inf)
    np.maximum(v, 0.0, out=v)
    np.minimum.at(feed_min, line[on], v[on])
    binding = _binding_per_line(plan, prog, t, v, line, on, n)
    rows = []
    for k in range(n + 1):
        if not (seconds[k] > 0 or length[k] > 0):
            continue
        moves = np.isfinite(feed_prog[k])
        rows.append({
            "line": k, "category": categories[k],
            "start_s": _round(start[k], 6), "duration_s": _round(seconds[k], 6), "length_mm": _round(length[k], 6),
            "feed_prog_mm_min": _round(feed_prog[k] * S_PER_MIN, 3) if moves else None,
            "feed_mean_mm_min": _round(length[k] / seconds[k] * S_PER_MIN, 3) if seconds[k] > 0 and moves else None,
            "feed_min_mm_min": _round(feed_min[k] * S_PER_MIN, 3) if moves else None,
            "binding_limit": binding.get(k, "none") if moves else None,
        })
    return rows


def _binding_per_line(plan, prog, t, v, line, on, n) -> dict[int, str]:
    """The limit with the largest time weight on each line's slow samples (v < SLOW_FEED_RATIO·F)."""
    vl = plan.limit
    held_by = binding_sample(v)
    reason = np.asarray(vl.reason, dtype=np.int64)[held_by]
    axis = np.asarray(vl.axis, dtype=np.int64)[held_by]
    weight = np.zeros(t.size)  # trapezoidal time weights: each sample owns half of each neighbouring interval
    if t.size > 1:
        half = 0.5 * np.diff(t)
        weight[:-1] += half
        weight[1:] += half
    slow = on & (prog > 0) & (v < SLOW_FEED_RATIO * prog)
    if not slow.any():
        return {}
    key = (line[slow] * len(LimitReason) + reason[slow]) * 4 + (axis[slow] + 1)
    keys, inverse = np.unique(key, return_inverse=True)
    total = np.bincount(inverse, weights=weight[slow])
    out: dict[int, tuple[float, str]] = {}
    for k, w in zip(keys.tolist(), total.tolist()):
        ln, rest = divmod(k, len(LimitReason) * 4)
        r, a = divmod(rest, 4)
        name = LimitReason(r).name.lower() + (f" ({'xyz'[a - 1]})" if a > 0 else "")
        if ln not in out or w > out[ln][0]:
            out[ln] = (w, name)
    return {ln: name for ln, (w, name) in out.items()}


def _round(x: float, digits: int) -> float | None:
    return round(float(x), digits) if np.isfinite(x) else None


def write_blocks(target: str | os.PathLike, result, times: BlockTimes) -> Path:
    """Write the table of ``result`` (atomically) to ``target``; returns its path."""
    rows = block_rows(result, times)
    if not rows:
        return atomic_write_text(target, ",".join(COLUMNS) + "\n")
    return write_csv(target, rows)
