"""What each NC line of a program is, and how long the simulation spends on it.

**Line categories** (the same rule for the measured and the predicted time, so that the two can
be compared line by line and category by category), first match wins:

``tool_change``  the line has ``M6`` (also ``T… M6``);
``spindle``      the lines after an ``M3``/``M4`` or an ``S`` change, up to and including the first
                 feed move (a line with M3/S that is itself a feed move is its own wait line): the
                 controller holds the first feed move until the spindle is at speed, and a
                 controller may show that wait on any line in between (the Hurco shows it on the
                 ``Z… M8`` rapid after ``G0 … S12000 M3``), so all of them count as waiting; the
                 short rapids among them are counted as waiting too;
``feed``         the line has a feed move (G1/G2/G3, splines, the feed parts of canned cycles);
``dwell``        the line has a dwell (G4) and no feed move;
``rapid``        the line has a G0 move (or ``G28``/``G30``/``G53``, which move at the rapid rate);
``other``        everything else: line 0 (before the first block: program start), program end
                 (``M30``, with the time until the controller reports completion), ``M0``/``M1``
                 stops, and lines that do not move (comments, modal settings, coolant).

The words are read from the file's text (``M6``, ``M3``/``M4``, ``S``, ``G28``…, comments in
parentheses and after ``;`` left out); the motions from the program's blocks.

**Predicted time per line** (:class:`LineTimer`): from the simulation's set-point rows.  Row k
stands for the IPO cycle [t_k, t_k+1) and counts for its NC line; where the line changes
between two moving rows, the cycle is split at the line boundaries of the feed plan
(``FeedPlan.line_start_s_mm``) in proportion to the arc length on each side, so a line's time is
continuous in the machine keys (a fit needs that) instead of a whole number of cycles.  The
last row (at rest at the end) stands for no time, and the last moving cycle is cut where the feed
plan ends: the stream's last row is the first cycle at or after that instant, so the cycle time
is rounded up to a whole cycle and the line times add up to the cycle time less that rounding
(less than one IPO cycle).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.nc import NcProgram
from controller.nc.blocks import Motion

CATEGORIES = ("feed", "rapid", "tool_change", "spindle", "dwell", "other")
_WORD = re.compile(r"([A-Z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")
_COMMENT = re.compile(r"\([^)]*\)?|;.*$")
_FEED_MOTIONS = {Motion.LINEAR, Motion.ARC_CW, Motion.ARC_CCW, Motion.SPLINE}
_MACHINE_MOVES = {28.0, 30.0, 53.0}


def file_lines(path: str | Path) -> list[str]:
    """The lines of a program file as the reader numbers them (``\\n``, ``\\r\\n`` or a lone ``\\r``),
    decoded as Latin-1 (every byte is a character, so the count never depends on the encoding)."""
    return Path(path).read_bytes().decode("latin-1").splitlines()


def _words(text: str) -> list[tuple[str, float]]:
    return [(letter, float(number)) for letter, number in _WORD.findall(_COMMENT.sub(" ", text.upper()))]


@dataclass(frozen=True, slots=True, eq=False)
class LineCategories:
    """Category code per line, (n_lines + 1,) int: index 0 is "before the first block"."""

    code: np.ndarray

    @property
    def n_lines(self) -> int:
        return self.code.size - 1

    def names(self) -> list[str]:
        return [CATEGORIES[c] for c in self.code]

    def split(self, seconds: np.ndarray) -> dict[str, float]:
        """Seconds per line (n_lines + 1,) -> seconds per category (every category present)."""
        sums = np.bincount(self.code, weights=np.asarray(seconds, dtype=float)[: self.code.size],
                           minlength=len(CATEGORIES))
        return {name: float(sums[i]) for i, name in enumerate(CATEGORIES)}


def line_categories(program: NcProgram, text_lines: list[str]) -> LineCategories:
    """The category of every line of the program (see the module docstring).

    Parameters
    ----------
    program : NcProgram
        The program as read (its blocks give each line's motions).
    text_lines : list of str
        The file's lines (:func:`file_lines`).
    """
    n = len(text_lines)
    motions: list[set] = [set() for _ in range(n + 1)]
    for b in program.blocks:
        if 1 <= b.line <= n:
            motions[b.line].add(b.motion)
    code = np.full(n + 1, CATEGORIES.index("other"), dtype=np.int64)
    waiting, speed = False, None
    for line in range(1, n + 1):
        words = _words(text_lines[line - 1])
        m_codes = {v for letter, v in words if letter == "M"}
        g_codes = {v for letter, v in words if letter == "G"}
        s_words = [v for letter, v in words if letter == "S"]
        moves = motions[line]
        feed = bool(moves & _FEED_MOTIONS)
        starts = bool(m_codes & {3.0, 4.0}) or any(v != speed for v in s_words)
        if s_words:
            speed = s_words[-1]
        if 6.0 in m_codes:
            category = "tool_change"
        elif (waiting or starts) and feed:
            category, waiting = "spindle", False
        elif waiting:
            category = "spindle"
        elif feed:
            category = "feed"
        elif Motion.DWELL in moves:
            category = "dwell"
        elif Motion.RAPID in moves or g_codes & _MACHINE_MOVES:
            category = "rapid"
        else:
            category = "other"
        if starts and not feed:
            waiting = True
        code[line] = CATEGORIES.index(category)
    return LineCategories(code)


class LineTimer:
    """``on_chunk`` hook of :func:`controller.simulate.simulate`: predicted seconds per NC line.

    Call :meth:`seconds` with the run's feed plan after the run (see the module docstring).
    Memory: one number per line plus one record per line change, whatever the run's length.
    """

    def __init__(self) -> None:
        self._per_line = np.zeros(0)
        self._last: tuple[float, float, int] | None = None
        self._moves: list[np.ndarray] = []  # (line before, line after, s before, s after, dt) per change
        self._last_move_line: int | None = None  # line of the last cycle in which s increased
        self._cycle_s = 0.0

    def _add(self, lines: np.ndarray, dt: np.ndarray) -> None:
        top = int(lines.max()) + 1 if lines.size else 0
        if top > self._per_line.size:
            self._per_line = np.concatenate([self._per_line, np.zeros(top - self._per_line.size)])
        self._per_line[: top] += np.bincount(lines, weights=dt, minlength=top)

    def __call__(self, rows, actual_mm=None) -> None:
        t, s, line = rows.t_s, rows.s_mm, np.asarray(rows.line, dtype=np.int64)
        if self._last is not None:
            t0, s0, l0 = self._last
            t, s, line = np.concatenate([[t0], t]), np.concatenate([[s0], s]), np.concatenate([[l0], line])
        self._cycle_s = float(rows.cycle_s)
        if t.size >= 2:
            dt = np.diff(t)
            self._add(line[:-1], dt)
            moving = np.flatnonzero(s[1:] > s[:-1])
            if moving.size:
                self._last_move_line = int(line[moving[-1]])
            change = np.flatnonzero((line[1:] != line[:-1]) & (s[1:] > s[:-1]))
            if change.size:
                self._moves.append(np.column_stack([line[change], line[change + 1], s[change], s[change + 1],
                                                    dt[change]]))
        self._last = (float(t[-1]), float(s[-1]), int(line[-1]))

    def seconds(self, plan, n_lines: int) -> np.ndarray:
        """Seconds per line, shape (n_lines + 1,) (index 0: rows before the first line, if any).

        Parameters
        ----------
        plan : FeedPlan
            The run's plan (its line table splits the cycles where the line changes).
        n_lines : int
            Lines of the program file.
        """
        out = np.zeros(max(n_lines + 1, self._per_line.size))
        out[: self._per_line.size] += self._per_line
        if self._moves:
            moves = np.concatenate(self._moves)
            starts, table = np.asarray(plan.line_start_s_mm, dtype=float), np.asarray(plan.line_no, dtype=np.int64)
            before, after = moves[:, 0].astype(np.int64), moves[:, 1].astype(np.int64)
            s0, s1, dt = moves[:, 2], moves[:, 3], moves[:, 4]
            i0 = np.searchsorted(starts, s0, side="right")  # first boundary after s0
            i1 = np.searchsorted(starts, s1, side="right")  # boundaries up to s1 (a row on one counts for it)
            ok = (i1 > i0) & (i0 >= 1)
            ok[ok] &= (table[i0[ok] - 1] == before[ok]) & (table[i1[ok] - 1] == after[ok])
            one = np.flatnonzero(ok & (i1 - i0 == 1))  # the usual case: one boundary in the cycle
            late = (s1[one] - starts[i0[one]]) / (s1[one] - s0[one]) * dt[one]
            np.add.at(out, before[one], -late)
            np.add.at(out, after[one], late)
            for k in np.flatnonzero(ok & (i1 - i0 > 1)):  # several short lines within one cycle
                edges = np.concatenate([[s0[k]], starts[i0[k]:i1[k]], [s1[k]]])
                np.add.at(out, table[i0[k] - 1:i1[k]], np.diff(edges) / (s1[k] - s0[k]) * dt[k])
                out[before[k]] -= dt[k]
        if self._last_move_line is not None and self._cycle_s > 0:
            # the stream's last plan row is the first cycle at or after the plan's end: cut the
            # last moving cycle where the plan ends, so the times do not jump by whole cycles
            cycle = self._cycle_s
            excess = math.ceil(plan.duration_s / cycle - 1e-9) * cycle - plan.duration_s
            out[self._last_move_line] -= min(max(excess, 0.0), cycle)
        return out[: n_lines + 1]
