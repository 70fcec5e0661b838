"""Interpolator: FeedPlan -> Trajectory (set-points every IPO cycle).

The plan is sampled at t = k·T_ipo in one vectorised call; positions come from the path's
vectorised r(s) (``position_at``).  Axis velocity, acceleration and jerk are backward finite
differences of the set-points, which is what the drives receive and what limit checks judge.
The last set-point is the first cycle at or after the end of the plan: at rest, at s = L.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Union

import numpy as np

from controller.planner.types import FeedPlan, PathSamples

PositionFunction = Callable[[np.ndarray], np.ndarray]
#: The per-row arrays of a Trajectory, in constructor order (after ``cycle_s``).
ROW_FIELDS = ("t_s", "s_mm", "feed_mm_s", "path_accel_mm_s2", "path_jerk_mm_s3", "line", "pos_mm")
#: Set-points evaluated per call of the position function.
POSITION_CHUNK = 1 << 20


@dataclass(frozen=True, slots=True, eq=False)
class Trajectory:
    """Commanded set-points, one row per IPO cycle (read-only arrays).

    Attributes
    ----------
    cycle_s : float
        IPO cycle T, s.
    t_s, s_mm, feed_mm_s, path_accel_mm_s2, path_jerk_mm_s3 : ndarray, shape (C,)
        Time, arc length, path speed, path acceleration and path jerk from the plan.
    line : ndarray of int, shape (C,)
        NC line being executed at each set-point.
    pos_mm : ndarray, shape (C, 3)
        Axis set-points r(s(t)).
    vel_mm_s, acc_mm_s2, jerk_mm_s3 : ndarray, shape (C, 3)
        First, second and third backward differences of ``pos_mm`` over T; the machine is at
        rest before t = 0, so the first rows are differences against that rest state.
        Computed on access (not stored: at 1e7 cycles they would take 720 MB); use
        :meth:`derivative` on slices for chunked work.
    """

    cycle_s: float
    t_s: np.ndarray
    s_mm: np.ndarray
    feed_mm_s: np.ndarray
    path_accel_mm_s2: np.ndarray
    path_jerk_mm_s3: np.ndarray
    line: np.ndarray
    pos_mm: np.ndarray

    def __post_init__(self) -> None:
        for name in self.__slots__:
            value = getattr(self, name)
            if isinstance(value, np.ndarray):
                value.setflags(write=False)

    def derivative(self, order: int, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Backward difference of ``order`` (1 velocity, 2 acceleration, 3 jerk) of the set-points
        ``start:stop``, (stop − start, 3) in mm/s^order (rest before t = 0)."""
        stop = self.t_s.size if stop is None else min(stop, self.t_s.size)
        lo = max(start - order, 0)
        x = self.pos_mm[lo:stop]
        if lo > start - order:  # before t = 0 the machine rests at the first set-point
            x = np.concatenate([np.repeat(self.pos_mm[:1], lo - (start - order), axis=0), x])
        d = np.diff(x, n=order, axis=0) / self.cycle_s**order
        return d[-(stop - start):] if stop > start else d[:0]

    def chunks(self, size: int):
        """The rows as consecutive :class:`SetpointChunk` of ``size`` rows (views, no copies)."""
        before = np.repeat(self.pos_mm[:1], 3, axis=0)
        for lo in range(0, self.t_s.size, size):
            hi = min(lo + size, self.t_s.size)
            rows = Trajectory(self.cycle_s, *(getattr(self, n)[lo:hi] for n in ROW_FIELDS))
            yield SetpointChunk(lo, rows, before, float(self.s_mm[hi]) if hi < self.t_s.size else float("nan"))
            before = np.concatenate([before, self.pos_mm[max(hi - 3, 0):hi]])[-3:]

    @property
    def vel_mm_s(self) -> np.ndarray:
        return self.derivative(1)

    @property
    def acc_mm_s2(self) -> np.ndarray:
        return self.derivative(2)

    @property
    def jerk_mm_s3(self) -> np.ndarray:
        return self.derivative(3)

    @property
    def duration_s(self) -> float:
        """Time of the last set-point, s."""
        return float(self.t_s[-1])


def hermite_position(samples: PathSamples) -> PositionFunction:
    """r(s) from the samples: quintic Hermite on (r, T, K) per interval (C2 between samples).

    Needs ``samples.position_mm``.  After a knee the interval starts along ``knee_dir_out``
    with zero curvature, so the corner stays sharp.  The path stage's own ``evaluate`` is
    exact and should be preferred for limit checks.
    """
    if samples.position_mm is None:
        raise ValueError("hermite_position: PathSamples.position_mm is required")
    s = samples.s_mm
    tan, curv = samples.tangent.copy(), samples.curvature.copy()
    if samples.knee_s_mm.size:
        k = samples.knee_index
        tan_out, curv_out = tan.copy(), curv.copy()
        tan_out[k], curv_out[k] = samples.knee_dir_out, 0.0
    else:
        tan_out, curv_out = tan, curv
    pos = samples.position_mm

    def position_at(s_mm: np.ndarray) -> np.ndarray:
        q = np.clip(np.asarray(s_mm, dtype=float).ravel(), s[0], s[-1])
        i = np.clip(np.searchsorted(s, q, side="right") - 1, 0, s.size - 2)
        h = (s[i + 1] - s[i])[:, None]
        u = ((q - s[i]) / h[:, 0])[:, None]
        u2, u3 = u * u, u * u * u
        u4, u5 = u3 * u, u3 * u2
        h0 = 1 - 10 * u3 + 15 * u4 - 6 * u5
        h1 = u - 6 * u3 + 8 * u4 - 3 * u5
        h2 = 0.5 * u2 - 1.5 * u3 + 1.5 * u4 - 0.5 * u5
        h3 = 0.5 * u3 - u4 + 0.5 * u5
        h4 = -4 * u3 + 7 * u4 - 3 * u5
        h5 = 10 * u3 - 15 * u4 + 6 * u5
        return (h0 * pos[i] + h1 * h * tan_out[i] + h2 * h * h * curv_out[i]
                + h3 * h * h * curv[i + 1] + h4 * h * tan[i + 1] + h5 * pos[i + 1])

    return position_at


def path_position(path) -> PositionFunction:
    """r(s) of the path stage's ``Path`` for the stream's chunks: ``s_mm (C,)`` non-decreasing
    -> (C, 3) mm (the path's exact evaluation, merged lookups)."""
    return lambda s_mm: path.evaluate(s_mm, 0, sorted_input=True)[0]


@dataclass(frozen=True, slots=True)
class Dwell:
    """A hold of the set-point: at arc length ``s_mm`` for ``cycles`` IPO cycles, for
    ``category`` (G4 "dwell", "tool_change", "spindle", "other": see
    :mod:`controller.path.events`); its held rows carry NC line ``line`` (None: the line of
    the block at ``s_mm``)."""

    s_mm: float
    cycles: int
    category: str = "dwell"
    line: int | None = None


def dwells(events, ipo_cycle_s: float) -> list[Dwell]:
    """The holds among a path's events (``s_mm``, ``dwell_s`` the hold in s, ``category``): G4
    dwells and the machine cycle's events (tool change, spindle, stops, program start and
    end), each rounded to whole IPO cycles; events without a hold are none."""
    return [Dwell(e.s_mm, int(round(e.dwell_s / ipo_cycle_s)), getattr(e, "category", "") or "dwell",
                  getattr(e, "line", None)) for e in events if e.dwell_s > 0]


@dataclass(frozen=True, slots=True, eq=False)
class SetpointChunk:
    """Rows ``start … start + n − 1`` of the set-point stream, with what finite differences
    across the chunk's first rows need.

    Attributes
    ----------
    start : int
        Index of the chunk's first row in the whole stream.
    rows : Trajectory
        The chunk's set-points (``t_s`` absolute).
    before_mm : ndarray, shape (3, 3)
        The three set-points before ``start`` (oldest first); before t = 0 the machine rests
        at the first set-point.
    next_s_mm : float
        s of the row after the chunk (NaN for the last chunk): a check whose window opens
        one cycle before an event must know that the next row reaches it.
    """

    start: int
    rows: Trajectory
    before_mm: np.ndarray
    next_s_mm: float = float("nan")

    def derivatives_t(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Velocity, acceleration and jerk of the chunk's set-points (backward differences over
        T, as :meth:`Trajectory.derivative`), axis-major: each (3, n) in mm/s, mm/s², mm/s³
        (axis-major, so numpy's loops run along contiguous rows)."""
        t = self.rows.cycle_s
        x = np.empty((3, self.rows.pos_mm.shape[0] + 3))
        x[:, :3] = self.before_mm.T
        x[:, 3:] = self.rows.pos_mm.T
        d1 = np.diff(x, axis=1)
        d2 = np.diff(d1, axis=1)
        d3 = np.diff(d2, axis=1)
        d1, d2 = d1[:, 2:], d2[:, 1:]
        d1 *= 1.0 / t
        d2 *= 1.0 / (t * t)
        d3 *= 1.0 / (t * t * t)
        return d1, d2, d3


class SetpointStream:
    """The plan sampled every IPO cycle, chunk by chunk (bounded memory for any run length).

    Parameters
    ----------
    plan : FeedPlan
    position : callable or PathSamples
        ``position_at(s_mm: (C,) sorted) -> (C, 3)``, or PathSamples (quintic Hermite).
    ipo_cycle_s : float
        Interpolation cycle T, s.
    dwells : sequence of Dwell
        Holds at points where the plan comes to rest; each repeats the last set-point at
        or before its s, then stands at the exact dwell point.  Holds on the same row follow
        each other in the given order (``holds`` keeps them, with their categories).
    chunk : int
        Rows per chunk.

    The stream has ``n_rows`` = ceil(duration / T) + 1 + the dwell cycles rows, from t = 0
    to the first cycle at or after the end of the plan (at rest at s = L).
    """

    def __init__(self, plan: FeedPlan, position: Union[PositionFunction, PathSamples], ipo_cycle_s: float,
                 dwells=(), chunk: int = POSITION_CHUNK) -> None:
        if not ipo_cycle_s > 0.0:
            raise ValueError(f"interpolate: ipo_cycle_s must be > 0, got {ipo_cycle_s}")
        self.plan, self.cycle_s, self.chunk = plan, float(ipo_cycle_s), int(chunk)
        self.position_at = hermite_position(position) if isinstance(position, PathSamples) else position
        self.n_plan = int(np.ceil(plan.duration_s / ipo_cycle_s - 1e-9)) + 1
        # the plan row each hold repeats (the last at or before its s); holds in row order, then
        # in s order (s never decreases along the stream), then as given
        located = [(self._last_row_at_or_before(d.s_mm + 1e-9), d.s_mm, k, d)
                   for k, d in enumerate(dwells) if d.cycles > 0]
        located.sort(key=lambda item: item[:3])
        self.holds: tuple[Dwell, ...] = tuple(item[3] for item in located)
        self.dwell_row = np.array([item[0] for item in located], dtype=np.int64)
        self.dwell_s_mm = np.array([d.s_mm for d in self.holds], dtype=float)
        self.dwell_cycles = np.array([int(d.cycles) for d in self.holds], dtype=np.int64)
        self.dwell_line = np.array([-1 if d.line is None else int(d.line) for d in self.holds], dtype=np.int64)
        before = np.concatenate([[0], np.cumsum(self.dwell_cycles)[:-1]]).astype(np.int64)
        self.held_first = self.dwell_row + 1 + before  # output row of each hold's first held row
        self.held_before = before  # held rows before each hold
        self.n_rows = self.n_plan + int(self.dwell_cycles.sum())
        self.dwell_total_s = float(self.dwell_cycles.sum()) * self.cycle_s

    def _last_row_at_or_before(self, s_mm: float) -> int:
        """The last plan row k with s(k·T) ≤ s_mm (s(t) never decreases: bisection)."""
        lo, hi = 0, self.n_plan - 1
        if self._plan_rows(np.array([hi]))[0][0] <= s_mm:
            return hi
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if self._plan_rows(np.array([mid]))[0][0] <= s_mm:
                lo = mid
            else:
                hi = mid
        return lo

    def first_plan_row_at_or_after(self, s_mm: np.ndarray) -> np.ndarray:
        """Per ``s_mm`` (any order), the first plan row k with s(k·T) ≥ s_mm (``n_plan`` if
        none): a vectorised bisection on the plan rows (s(t) never decreases)."""
        target = np.asarray(s_mm, dtype=float).ravel()
        lo = np.zeros(target.size, np.int64)  # s(lo·T) < target unless lo is the answer (row 0)
        hi = np.full(target.size, self.n_plan, np.int64)  # s(hi·T) ≥ target (hi = n_plan: none)
        first = self._plan_rows(np.zeros(1, np.int64))[0][0]
        done = target <= first
        hi[done] = 0
        while True:
            open_ = (hi - lo > 1) & ~done
            if not open_.any():
                break
            mid = (lo[open_] + hi[open_]) // 2
            order = np.argsort(mid, kind="stable")
            s_mid = np.empty(mid.size)
            s_mid[order] = self._plan_rows(mid[order])[0]
            at_or_after = s_mid >= target[open_]
            sel = np.flatnonzero(open_)
            hi[sel[at_or_after]] = mid[at_or_after]
            lo[sel[~at_or_after]] = mid[~at_or_after]
        return hi

    def held_rows(self, lo: int, hi: int) -> np.ndarray:
        """For output rows ``lo … hi − 1``: the index into ``holds`` of the hold each row is part
        of, −1 for rows of the plan."""
        _, held = self._locate(np.arange(lo, hi, dtype=np.int64))
        return np.full(hi - lo, -1, np.int64) if held is None else held

    def _plan_rows(self, p: np.ndarray):
        """(s, v, a, j) at plan rows ``p`` (sorted); the last row is at rest at s = L."""
        s, v, a, j = self.plan.sample(p * self.cycle_s, sorted_input=True)
        last = p == self.n_plan - 1
        if last.any():
            s[last], v[last], a[last], j[last] = self.plan.length_mm, 0.0, 0.0, 0.0
        return s, v, a, j

    def _locate(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Per output row, the plan row behind it (a held row repeats its dwell's row) and the
        dwell that holds it (−1 for plan rows; None without dwells)."""
        if not self.dwell_row.size:
            return r, None
        i = np.searchsorted(self.held_first, r, side="right") - 1  # last dwell starting at or before r
        ic = np.maximum(i, 0)
        held = np.where((i >= 0) & (r < self.held_first[ic] + self.dwell_cycles[ic]), ic, -1)
        after = np.where(i >= 0, self.held_before[ic] + self.dwell_cycles[ic], 0)
        return np.where(held >= 0, self.dwell_row[ic], r - after), held

    def rows(self, lo: int, hi: int) -> Trajectory:
        """Set-points ``lo … hi − 1`` of the stream."""
        r = np.arange(lo, hi, dtype=np.int64)
        p, held = self._locate(r)
        s, v, a, j = self._plan_rows(p)
        line = self.plan.line_at(s, sorted_input=True)
        if held is not None and (held >= 0).any():
            is_held = held >= 0
            # the hold's s, or the row it repeats where that is up to 1e-9 mm past it (rounding):
            # s never decreases
            s[is_held] = np.maximum(self.dwell_s_mm[held[is_held]], s[is_held])
            v[is_held] = a[is_held] = j[is_held] = 0.0
            own = self.dwell_line[held[is_held]]  # the NC line of the hold (the G4, the M6 ...)
            line[is_held] = np.where(own >= 0, own, line[is_held])
        pos = np.asarray(self.position_at(s), dtype=float).reshape(s.size, 3)
        return Trajectory(self.cycle_s, r * self.cycle_s, s, v, a, j, line, pos)

    def __iter__(self):
        """SetpointChunk after SetpointChunk (``chunk`` rows each), in order."""
        return self.chunks(self.chunk)

    def chunks(self, size: int):
        """SetpointChunk after SetpointChunk of ``size`` rows, in order."""
        before = None
        for lo in range(0, self.n_rows, size):
            hi = min(lo + size, self.n_rows)
            rows = self.rows(lo, hi)
            if before is None:  # at rest before t = 0
                before = np.repeat(rows.pos_mm[:1], 3, axis=0)
            next_s = float(self._plan_rows(self._locate(np.array([hi]))[0])[0][0]) if hi < self.n_rows else float("nan")
            yield SetpointChunk(lo, rows, before, next_s)
            before = np.concatenate([before, rows.pos_mm[-3:]])[-3:]


def concatenate(chunks) -> Trajectory:
    """One Trajectory from consecutive chunks' rows (Trajectory objects)."""
    chunks = list(chunks)
    if len(chunks) == 1:
        return chunks[0]
    return Trajectory(chunks[0].cycle_s, *(np.concatenate([getattr(c, n) for c in chunks]) for n in ROW_FIELDS))


def interpolate(plan: FeedPlan, position: Union[PositionFunction, PathSamples],
                ipo_cycle_s: float, dwells=()) -> Trajectory:
    """Sample the plan every IPO cycle, the whole run in memory (see :class:`SetpointStream`
    to go chunk by chunk).

    Parameters
    ----------
    plan : FeedPlan
        The feed plan along s.
    position : callable or PathSamples
        ``position_at(s_mm: (C,)) -> (C, 3)`` (the path's vectorised evaluate), or the
        PathSamples (quintic Hermite through their positions, see ``hermite_position``).
    ipo_cycle_s : float
        Interpolation cycle T, s.
    dwells : sequence of Dwell
        Holds of the set-point (G4).

    Returns
    -------
    Trajectory
        C = ceil(duration / T) + 1 set-points (plus the dwell cycles), from t = 0 to the
        first cycle at or after the end of the plan.
    """
    stream = SetpointStream(plan, position, ipo_cycle_s, dwells)
    return concatenate(c.rows for c in stream)
