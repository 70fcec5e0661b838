"""The per-IPO-cycle stages of one run, chunk by chunk: bounded memory for any program length.

    for chunk in SetpointStream(plan, r, T_ipo, dwells).chunks(n):  controller/ipo/setpoints.py
        error  = drives.following_error_t(chunk positions, ffw mask)  controller/drives/servo.py (DriveStream)
        checks.update(chunk, its derivatives)                         controller/ipo/limits.py (LimitChecker)
        running measures (contour, following error, feed shares) here
        keep every k-th row for the analysis and the figures; hand every row to ``on_chunk``

Every measure in :class:`CycleRun` is taken over **every** IPO cycle; only the arrays kept
for the analysis and the figures are decimated (``stride`` > 1 on runs longer than
``KEEP_ROWS`` cycles).  A chunk of 65,536 rows keeps each stage's temporaries in cache.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controller.ipo.setpoints import ROW_FIELDS, SetpointStream, Trajectory
from controller.ipo.limits import LimitChecker, LimitReport, LimitViolation
from controller.drives.servo import AxisResponse, DriveStream

#: Rows per chunk of the cycle loop.
CHUNK_ROWS = 1 << 16
#: At most this many rows are kept for the analysis and the figures (every k-th beyond); the
#: same budget as the exact error measures (``controller.analysis.run_report.MAX_EXACT_SAMPLES``),
#: which then use the kept rows as they are.
KEEP_ROWS = 500_000

ChunkHook = Callable[[Trajectory, np.ndarray], None]


@dataclass(frozen=True, slots=True, eq=False)
class CycleRun:
    """What the cycle loop measured over every IPO cycle, and the rows it kept.

    Attributes
    ----------
    n_rows : int
        IPO cycles in the run (set-points, dwell holds included).
    cycle_time_s : float
        Time of the last set-point, s.
    stride : int
        Every ``stride``-th row was kept (and the last one).
    trajectory : Trajectory
        The kept set-points (every row when ``stride`` is 1).
    response : AxisResponse
        Actual positions and following errors of the kept rows, (K, 3) mm.
    contour_first_order_mm : ndarray, shape (K,)
        First-order contour error of the kept rows, mm.
    max_contour_first_order_mm, rms_contour_first_order_mm : float
        First-order contour error over every cycle, mm.
    max_following_per_axis_mm : ndarray, shape (3,)
        Largest |following error| per axis over every cycle, mm.
    time_share_below_50pct, time_share_below_90pct : float
        Share of the moving cycles whose path speed is below 50 % / 90 % of the programmed feed.
    limits : LimitReport
        The limit checks over every cycle: violations, exemptions by rule, limit use
        (``violations`` is ``limits.violations``).
    """

    n_rows: int
    cycle_time_s: float
    stride: int
    trajectory: Trajectory
    response: AxisResponse
    contour_first_order_mm: np.ndarray
    max_contour_first_order_mm: float
    rms_contour_first_order_mm: float
    max_following_per_axis_mm: np.ndarray
    time_share_below_50pct: float
    time_share_below_90pct: float
    limits: LimitReport

    @property
    def violations(self) -> tuple[LimitViolation, ...]:
        return self.limits.violations


def contour_error_first_order(velocity_mm_s: np.ndarray, error_mm: np.ndarray) -> np.ndarray:
    """Distance of the actual position from the commanded path, to first order, mm (n,).

    The part of (actual − commanded) = −error normal to the path direction, which is the
    direction of the commanded axis velocity (exact for the contour error of a straight path,
    and to first order in error/radius on curves).  At rest the whole deviation counts.
    ``velocity_mm_s`` and ``error_mm`` are axis-major, (3, n).  With u = v/|v|:
    |e − (e·u)·u|² = |e|² − (e·u)².
    """
    v, e = velocity_mm_s, error_mm
    speed2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    dot = e[0] * v[0] + e[1] * v[1] + e[2] * v[2]
    along2 = np.divide(dot * dot, speed2, out=np.zeros_like(speed2), where=speed2 > 1e-18)
    total2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    return np.sqrt(np.maximum(total2 - along2, 0.0))


class _Kept:
    """Rows 0, k, 2k, … and the last one of the stream, filled chunk by chunk into arrays
    allocated once (no per-chunk copies, no concatenation)."""

    def __init__(self, n: int, stride: int, cycle_s: float) -> None:
        self.n, self.stride, self.cycle_s = n, stride, cycle_s
        self.size = -(-n // stride) + (1 if (n - 1) % stride else 0)
        self.fields = {k: np.empty(self.size, dtype=np.int64 if k == "line" else float) for k in ROW_FIELDS[:-1]}
        self.fields["pos_mm"] = np.empty((self.size, 3))
        self.error_mm = np.empty((self.size, 3))
        self.contour_mm = np.empty(self.size)
        self.filled = 0

    def add(self, start: int, rows: Trajectory, error: np.ndarray, contour: np.ndarray) -> None:
        n_rows = rows.t_s.size
        picks = [slice((-start) % self.stride, None, self.stride)]
        if start + n_rows == self.n and (self.n - 1) % self.stride:
            picks.append(slice(n_rows - 1, None))  # the last row (at rest at the end)
        for pick in picks:
            count = len(range(*pick.indices(n_rows)))
            out = slice(self.filled, self.filled + count)
            for k, arr in self.fields.items():
                arr[out] = getattr(rows, k)[pick]
            self.error_mm[out] = error[pick]
            self.contour_mm[out] = contour[pick]
            self.filled += count

    def trajectory(self) -> Trajectory:
        assert self.filled == self.size
        return Trajectory(self.cycle_s, *(self.fields[k] for k in ROW_FIELDS))


def run_cycles(stream: SetpointStream, drives: DriveStream, checker: LimitChecker,
               programmed_feed: Callable[[np.ndarray], np.ndarray],
               on_chunk: ChunkHook | None = None, chunk_rows: int = CHUNK_ROWS,
               keep_rows: int = KEEP_ROWS) -> CycleRun:
    """Run the set-points of ``stream`` through the drives, the limit checks and the measures.

    Parameters
    ----------
    stream : SetpointStream
    drives : DriveStream
        Its ``feedforward_at`` (if any) gives the FFWON mask of each chunk's rows.
    checker : LimitChecker
    programmed_feed : callable
        ``(s_mm (n,) sorted) -> programmed feed (n,) mm/s`` (for the time shares below 50/90 %).
    on_chunk : callable, optional
        Called with every chunk's set-points and actual positions (n, 3) mm, in order (the trace).
    chunk_rows, keep_rows : int
        Rows per chunk; at most about this many rows kept.
    """
    n = stream.n_rows
    stride = max(1, -(-n // keep_rows))
    kept = _Kept(n, stride, stream.cycle_s)
    sum_sq, max_contour = 0.0, 0.0
    max_err = np.zeros(3)
    moving = below50 = below90 = 0
    for chunk in stream.chunks(int(chunk_rows)):
        rows = chunk.rows
        mask = drives.feedforward_at(rows.s_mm) if drives.feedforward_at is not None else None
        cmd_t = np.ascontiguousarray(rows.pos_mm.T)
        error_t = drives.following_error_t(cmd_t, mask)
        derivatives = chunk.derivatives_t()
        checker.update(chunk, derivatives)
        contour = contour_error_first_order(derivatives[0], error_t)
        sum_sq += float(np.dot(contour, contour))
        max_contour = max(max_contour, float(contour.max()))
        for i in range(3):
            max_err[i] = max(max_err[i], float(error_t[i].max()), -float(error_t[i].min()))
        error = error_t.T
        prog = programmed_feed(rows.s_mm)
        feed = rows.feed_mm_s
        move = feed > 0
        moving += int(np.count_nonzero(move))
        # feed / prog < x for prog > 0 (prog ≤ 0 counts as at the feed)
        below50 += int(np.count_nonzero(move & (feed < 0.5 * prog)))
        below90 += int(np.count_nonzero(move & (feed < 0.9 * prog)))
        if on_chunk is not None:
            on_chunk(rows, rows.pos_mm - error)
        kept.add(chunk.start, rows, error, contour)
    traj = kept.trajectory()
    actual = traj.pos_mm - kept.error_mm
    for arr in (actual, kept.error_mm, kept.contour_mm):
        arr.setflags(write=False)
    n_moving = max(moving, 1)
    return CycleRun(
        n_rows=n, cycle_time_s=float(traj.t_s[-1]), stride=stride, trajectory=traj,  # (the last row is kept)
        response=AxisResponse(actual, kept.error_mm), contour_first_order_mm=kept.contour_mm,
        max_contour_first_order_mm=max_contour, rms_contour_first_order_mm=float(np.sqrt(sum_sq / n)),
        max_following_per_axis_mm=max_err,
        time_share_below_50pct=below50 / n_moving, time_share_below_90pct=below90 / n_moving,
        limits=checker.report(),
    )
