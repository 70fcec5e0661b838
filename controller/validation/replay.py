"""Override replay: the log's override changes in time -> per-block factors -> the program with them.

The operator's feed override scales the programmed feed of every feed move while it is in
effect.  The log gives the override as a step function of time and the block being executed;
the simulation needs it per block.  For each block of the program (execution order) this finds
the log segment it ran in (:func:`block_segments`) and takes the **time-weighted mean override
over that segment**: a block that runs at feed F for a length L under an override o(t) takes
the time T with ∫ o(t)·F dt = L, so the mean of o over its measured time is the constant
override that gives the same time, including a pause at 0 % inside the block.  A segment whose
mean is 0 (the override was 0 for the whole of it, which a moving block cannot be) takes the
first non-zero value after it, else the last one before it, else 100 %.

:func:`apply_overrides` returns the program with every feed move's ``feed_mm_s`` multiplied by its
factor: an ``NcProgram`` transform, the planner is not changed.  Rapids run at the machine's
rapid rate, which is not a block value: the rapid override is returned as **one** factor for the
machine's rapid keys (:func:`rapid_overrides`), the time-weighted mean over the rapid blocks'
segments when it changes during the run (a warning says so).

Block-to-segment alignment: the log shows a sample of the executed lines in order.  Walking the
blocks in execution order, the current segment advances to the next one when the block's line
is the next segment's line; segments on lines without blocks (``T3 M6``, a comment) are passed
when a segment after them is the block's line, or when the block's line comes after them in the
file.  This is exact for programs that run their lines in file order; in a loop a block is
matched to the first showing of its line not yet passed (a line the log skipped in one pass
may be matched to its next pass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.nc import NcProgram
from controller.nc.blocks import Motion
from controller.validation.shdr import DEFAULT_OVERRIDE_PCT, LINE_UNKNOWN, MeasuredRun, OverrideHistory

_FEED_MOTIONS = (Motion.LINEAR, Motion.ARC_CW, Motion.ARC_CCW, Motion.SPLINE)
PERCENT = 100.0


def block_segments(program: NcProgram, run: MeasuredRun) -> np.ndarray:
    """The run's segment in which each block of the program ran, (B,) int (see the module docstring)."""
    seg_lines = run.segment_line
    with_blocks = {b.line for b in program.blocks}
    out = np.zeros(len(program.blocks), dtype=np.int64)
    j, n = 0, seg_lines.size
    for i, block in enumerate(program.blocks):
        line = block.line
        while True:
            k = _next_known(seg_lines, j + 1)
            if k >= n:
                break
            nxt = int(seg_lines[k])
            if nxt == line:
                j = k
                break
            if nxt in with_blocks:
                break
            # a segment on a line without blocks (T3 M6, a comment): passed when a segment after it
            # (past more such lines) is this block's line, or when the block comes after it in the file
            m = k
            while m < n and (seg_lines[m] == LINE_UNKNOWN or int(seg_lines[m]) not in with_blocks):
                m += 1
            if m < n and int(seg_lines[m]) == line:
                j = m
                break
            if line > nxt:
                j = k
                continue
            break
        out[i] = j
    return out


def _next_known(seg_lines: np.ndarray, k: int) -> int:
    """The first segment at or after ``k`` whose line is known (not UNAVAILABLE)."""
    while k < seg_lines.size and seg_lines[k] == LINE_UNKNOWN:
        k += 1
    return k


def segment_means(history: OverrideHistory, run: MeasuredRun) -> np.ndarray:
    """Time-weighted mean override of each segment of the run, (S,) % (zero means replaced, see above)."""
    mean = history.mean(run.segment_t0_s, run.segment_t1_s)
    zero = np.flatnonzero(~(mean > 0))
    if zero.size:
        t, p = history.t_s, history.percent
        for k in zero:
            later = np.flatnonzero((t > run.segment_t0_s[k]) & (p > 0))
            earlier = np.flatnonzero((t <= run.segment_t0_s[k]) & (p > 0))
            mean[k] = p[later[0]] if later.size else p[earlier[-1]] if earlier.size else DEFAULT_OVERRIDE_PCT
    return mean


@dataclass(frozen=True, slots=True, eq=False)
class BlockOverrides:
    """Override factors per block of a program (execution order), as fractions (1.0 = 100 %).

    feed : (B,) factor on each block's feed (used on feed moves);
    rapid : float, the one factor on the machine's rapid rate;
    rapid_varies : True when the log's rapid override changed during the rapid blocks (then
        ``rapid`` is its time-weighted mean over their segments);
    run : the run they come from.
    """

    feed: np.ndarray
    rapid: float
    rapid_varies: bool
    run: MeasuredRun

    @property
    def identity(self) -> bool:
        """True when the replay changes nothing (every factor 1)."""
        return bool(np.all(self.feed == 1.0)) and self.rapid == 1.0

    def key(self) -> tuple:
        """Hashable identity of the factors (runs with equal factors share one simulation)."""
        return (self.feed.tobytes(), self.rapid)

    def warnings(self) -> list[str]:
        if not self.rapid_varies:
            return []
        return [f"{self.run.label}: Rapid_Override changed during the run; replayed as its time-weighted mean "
                f"{self.rapid * PERCENT:.1f} % over the rapid blocks (per-block rapid override is not modelled)"]


def block_overrides(program: NcProgram, run: MeasuredRun) -> BlockOverrides:
    """The run's feed and rapid overrides per block of ``program`` (see the module docstring)."""
    seg = block_segments(program, run)
    feed = segment_means(run.feed_override, run)[seg] / PERCENT
    rapid_means = segment_means(run.rapid_override, run)
    rapid_blocks = np.array([b.motion is Motion.RAPID for b in program.blocks], dtype=bool)
    used = np.unique(seg[rapid_blocks])
    if used.size == 0:
        return BlockOverrides(feed, float(run.rapid_override.percent[0]) / PERCENT, False, run)
    values = rapid_means[used]
    if np.ptp(values) == 0:
        return BlockOverrides(feed, float(values[0]) / PERCENT, False, run)
    width = run.segment_t1_s[used] - run.segment_t0_s[used]
    mean = float(np.sum(values * width) / np.sum(width)) if np.sum(width) > 0 else float(np.mean(values))
    return BlockOverrides(feed, mean / PERCENT, True, run)


def apply_overrides(program: NcProgram, overrides: BlockOverrides) -> NcProgram:
    """The program with every feed move's ``feed_mm_s`` multiplied by its block's factor.

    Other blocks (rapids, dwells, stops) are unchanged: the rapid factor goes to the machine
    (:func:`rapid_overrides`).
    """
    if len(overrides.feed) != len(program.blocks):
        raise ValueError(f"apply_overrides: {len(overrides.feed)} factors for {len(program.blocks)} blocks")
    blocks = tuple(b._replace(feed_mm_s=b.feed_mm_s * float(f)) if b.motion in _FEED_MOTIONS and f != 1.0 else b
                   for b, f in zip(program.blocks, overrides.feed.tolist()))
    return NcProgram(program.file, program.dialect, program.dialect_reason, blocks, program.warnings,
                     dict(program.warning_counts), program.lines_read)


def rapid_overrides(machine_dict: dict, factor: float) -> list[str]:
    """``--set`` overrides that scale the machine's rapid rates by ``factor``: every key whose name
    has ``rapid`` and ends in ``_mm_s`` (``controller.rapid_feed_mm_s``, per-axis rapid rates).
    Empty when ``factor`` is 1."""
    if factor == 1.0:
        return []
    out = []

    def walk(node: dict, prefix: str) -> None:
        for key, value in node.items():
            name = f"{prefix}{key}"
            if isinstance(value, dict):
                walk(value, name + ".")
            elif "rapid" in key and key.endswith("_mm_s") and isinstance(value, (int, float)) and math.isfinite(value):
                out.append(f"{name}={float(value) * factor!r}")

    walk(machine_dict, "")
    return out
