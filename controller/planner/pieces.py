"""Piece solvers for the SOFT planner: one profile per piece between critical points.

A piece goes from (0, v0, a = 0) to (d, v1, a = 0) along s.  ``PieceTable`` holds the seven
constant-jerk phases of each piece (ruckig's ``profiles[0][0]`` layout: durations t and jerks j
per phase, position p, speed v and acceleration a at the eight phase boundaries).  Solvers, all
closed form and vectorised over the pieces:

* ``solve_step``: pieces whose top speed is their faster end (an S-curve change followed or
  preceded by a cruise): most pieces on a v_lim flank.
* ``solve_peak``: the general time-optimal piece: rise to the highest peak that fits (at most
  v_max), cruise, fall; the peak is a 1-D root (``peak_changes``, Newton in sqrt(Δv)).  It
  matches ruckig 1-DoF to 1e-9 in duration (tests) at ~1/20 of its cost per piece: a CAM
  program with a knee at every joint has one such piece per block.
* ``solve_piece``: ``solve_peak`` checked row by row, ruckig (``Ruckig1D``) for any row that
  does not end exactly (a safety net).
* ``solve_local``: the pieces with the piece-wide limits, then re-planned with the lowest
  budget over the samples each phase runs over.

Helpers evaluate pieces at given distances (``speed_at``) and check them (``check_monotone``).
"""

from __future__ import annotations

import numpy as np
import ruckig

from controller.planner.budget import PathBudget, transposed
from controller.planner.types import PlannerInternalError, VelocityLimit


def range_reduce(ufunc, x: np.ndarray, lo: np.ndarray, hi: np.ndarray, fill: float,
                 x_filled: np.ndarray | None = None) -> np.ndarray:
    """ufunc.reduce of x over each inclusive index range [lo_k, hi_k] (vectorised, any order).

    ``x_filled``: ``np.append(x, fill)`` if already made (callers reducing the same x again and
    again save the copy).
    """
    idx = np.empty(2 * lo.size, dtype=np.int64)
    idx[0::2], idx[1::2] = lo, hi + 1
    return ufunc.reduceat(np.append(x, fill) if x_filled is None else x_filled, idx)[0::2]


class PieceTable:
    """ruckig phases of the pieces between chain points, rows aligned with the pieces.

    One (m, 38) buffer holds every row (t | j | p | v | a); ``t``, ``j`` (m, 7) and ``p``,
    ``v``, ``a`` (m, 8) are views into it, so copying rows between tables is one gather.
    """

    WIDTH = 38

    def __init__(self, m: int, buf: np.ndarray | None = None, cols: np.ndarray | None = None):
        self.buf = np.zeros((m, self.WIDTH)) if buf is None else buf
        b = self.buf
        self.t, self.j, self.p, self.v, self.a = b[:, 0:7], b[:, 7:14], b[:, 14:22], b[:, 22:30], b[:, 30:38]
        # ``cols``: the same rows axis-major (38, m), if already made: ``axis_major()`` returns
        # it, so the table must not change afterwards (the SOFT planner's final table)
        self._cols = cols

    def take(self, other: "PieceTable", rows_new: np.ndarray, rows_old: np.ndarray) -> None:
        self.buf[rows_new] = np.take(other.buf, rows_old, axis=0)

    def axis_major(self, cols: np.ndarray | None = None) -> np.ndarray:
        """The whole buffer as (38, m), contiguous per column (``cols`` if given: the block
        ``solve_piece`` returned for this table)."""
        if cols is not None:
            return cols
        return self._cols if self._cols is not None else transposed(self.buf)

    def rows(self, rows: np.ndarray) -> "PieceTable":
        """A copy of rows ``rows`` as a table of its own."""
        return PieceTable(rows.size, np.take(self.buf, rows, axis=0))


class Ruckig1D:
    """One reusable 1-DoF ruckig instance for rest-free, acceleration-free piece ends."""

    def __init__(self):
        self.otg = ruckig.Ruckig(1)
        self.inp = ruckig.InputParameter(1)
        self.traj = ruckig.Trajectory(1)
        self.inp.current_position = [0.0]
        self.inp.current_acceleration = [0.0]
        self.inp.target_acceleration = [0.0]

    def solve(self, prof: PieceTable, rows: np.ndarray, d, v0, v1, vmax, a_up, a_down, j) -> None:
        """Fill ``prof`` rows with the time-optimal profiles (0, v0, 0) -> (d, v1, 0).

        ``a_up``/``a_down`` bound the positive/negative path acceleration (both > 0).
        """
        inp, otg, traj = self.inp, self.otg, self.traj
        out_t, out_j, out_p, out_v, out_a = [], [], [], [], []
        for row, args in zip(rows.tolist(), zip(d.tolist(), v0.tolist(), v1.tolist(), vmax.tolist(),
                                                a_up.tolist(), a_down.tolist(), j.tolist())):
            di, v0i, v1i, vmi, aui, adi, ji = args
            inp.target_position = [di]
            inp.current_velocity = [v0i]
            inp.target_velocity = [v1i]
            inp.max_velocity = [vmi]
            inp.max_acceleration = [aui]
            inp.min_acceleration = [-adi]
            inp.max_jerk = [ji]
            result = otg.calculate(inp, traj)
            if result not in (ruckig.Result.Working, ruckig.Result.Finished):
                raise PlannerInternalError(f"ruckig failed ({result}): d={di} v0={v0i} v1={v1i} "
                                           f"vmax={vmi} a=+{aui}/-{adi} j={ji}", piece=row)
            ph = traj.profiles[0][0]
            out_t.append(ph.t)
            out_j.append(ph.j)
            out_p.append(ph.p)
            out_v.append(ph.v)
            out_a.append(ph.a)
        if rows.size:
            prof.t[rows], prof.j[rows], prof.p[rows] = out_t, out_j, out_p
            prof.v[rows], prof.a[rows] = out_v, out_a


def _phase_ranges_axis_major(vl: VelocityLimit, chain: np.ndarray, cols: np.ndarray, pieces: np.ndarray):
    """``_phase_ranges`` of a table given axis-major (``PieceTable.axis_major``, (38, r)), as
    phase-major (7, r) arrays lo, hi (the same values: lo[k, i] is row i's phase k).

    Phase-major, the per-phase values (7, r) stay contiguous per phase, and the reductions over
    a row's seven phases become element-wise operations on seven contiguous rows.
    """
    s = vl.s_mm
    c_lo = chain[pieces]
    s_lo, s_hi = s[c_lo], s[chain[pieces + 1]]
    p = cols[14:22]  # (8, r): the phase boundaries' positions
    if np.all(p[0] == 0.0):  # phase 0 starts at the chain point itself: no search for it
        bounds = p[1:] + s_lo
        np.maximum(bounds, s_lo, out=bounds)  # np.clip(bounds, s_lo, s_hi): phase k runs to bounds[k]
        np.minimum(bounds, s_hi, out=bounds)
        right = _search_right(s, bounds, s_lo, c_lo + 1)
        # s[c_lo] <= bound, so right >= c_lo + 1 (a NaN bound searches to N): right - 1 is a sample;
        # side="left" from side="right": one less where the bound is a sample (s strictly increases)
        left = right - (s[right - 1] == bounds)
        lo = np.empty(right.shape, dtype=right.dtype)
        lo[0] = c_lo  # searchsorted(s, s[c], "right") - 1
        lo[1:] = right[:6] - 1
        hi = np.maximum(np.minimum(left, s.size - 1), lo)
    else:
        bounds = np.clip(p + s_lo, s_lo, s_hi)  # phase k runs from bounds[k] to bounds[k + 1]
        right = np.searchsorted(s, bounds.ravel(), side="right").reshape(bounds.shape)
        left = right - (s[np.maximum(right - 1, 0)] == bounds)
        lo = np.maximum(right[:7] - 1, 0)
        hi = np.maximum(np.minimum(left[1:], s.size - 1), lo)
    return lo, hi


def _search_right(s: np.ndarray, bounds: np.ndarray, before: np.ndarray, before_right: np.ndarray) -> np.ndarray:
    """``np.searchsorted(s, bounds, side="right")`` for phase bounds (7, r), searching only the
    bounds that differ from the one before (a phase of zero duration ends where the previous one
    does: about a third of them); the row before the first is ``before`` (r,), whose answer is
    ``before_right``.  Equal keys have equal answers, so this gives the same indices.
    """
    prev = np.empty_like(bounds)
    prev[0], prev[1:] = before, bounds[:-1]
    need = bounds != prev  # (a NaN bound is searched)
    at = np.flatnonzero(need)
    right = np.empty(bounds.shape, dtype=np.int64)
    right.ravel()[at] = np.searchsorted(s, bounds.ravel()[at], side="right")
    last = before_right
    for k in range(bounds.shape[0]):
        np.copyto(right[k], last, where=~need[k])
        last = right[k]
    return right


def _phase_limits(budget: PathBudget, vl: VelocityLimit, chain: np.ndarray, prof: PieceTable,
                  pieces: np.ndarray, active: np.ndarray, cols: np.ndarray | None = None):
    """The lowest acceleration and jerk budget over the samples of each active phase (r, 7),
    mm/s² and mm/s³ (inf for the others).

    Computed phase-major: the results are (r, 7) views of contiguous (7, r) arrays, like
    ``_phase_use``'s (``cols``: the table axis-major, if made).
    """
    lo, hi = _phase_ranges_axis_major(vl, chain, prof.axis_major(cols), pieces)
    active = np.ascontiguousarray(active.T).ravel()
    act = np.flatnonzero(active)
    a_lim, j_lim = np.full(lo.size, np.inf), np.full(lo.size, np.inf)
    if act.size:
        a_lim[act], j_lim[act] = budget.range_min(np.take(lo, act), np.take(hi, act))
    return a_lim.reshape(lo.shape).T, j_lim.reshape(lo.shape).T


def _sel(prof: PieceTable, rows) -> np.ndarray:
    """The buffer rows ``rows`` of ``prof`` (all of it for None)."""
    return prof.buf if rows is None else np.take(prof.buf, rows, axis=0)


def phase_top_speed(prof: PieceTable, rows: np.ndarray | None = None) -> np.ndarray:
    """Top speed of each phase (r, 7) of pieces ``rows`` (an acceleration zero inside counts);
    every row for ``rows = None``."""
    b = prof.axis_major() if rows is None else transposed(_sel(prof, rows))
    return _top_speed(b[0:7], b[7:14], b[22:29], b[23:30], b[30:37]).T  # on contiguous (7, r) columns


def _top_speed(t, j, v0, v1, a0):
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(j != 0.0, -a0 / j, -1.0)
    inside = (tau > 0.0) & (tau < t)
    return np.maximum(np.maximum(v0, v1), np.where(inside, v0 + 0.5 * a0 * tau, 0.0))


def _phase_use(prof: PieceTable, cols: np.ndarray | None = None):
    """Per phase (r, 7) of every row: top speed, largest positive and negative acceleration,
    |jerk|, live."""
    # axis-major copy: the (7, r) phase columns are contiguous (the results are their (r, 7)
    # transposes, the same numbers element by element)
    b = prof.axis_major(cols)
    t, j = b[0:7], b[7:14]
    a0, a1 = b[30:37], b[31:38]
    live = t > 0.0
    v_top = _top_speed(t, j, b[22:29], b[23:30], a0)
    up = np.where(live, np.maximum(np.maximum(a0, a1), 0.0), 0.0)
    down = np.where(live, np.maximum(-np.minimum(a0, a1), 0.0), 0.0)
    return v_top.T, up.T, down.T, np.where(live, np.abs(j), 0.0).T, live.T


def _fits(budget: PathBudget, vl, chain, prof: PieceTable, pieces: np.ndarray, cols: np.ndarray | None = None):
    """(fit, top speed) per row of ``prof`` (the pieces ``pieces``): True if every phase keeps
    within the budgets of the samples it runs over, and the row never reverses."""
    v_top, up, down, jerk, live = _phase_use(prof, cols)
    active = (up > 0.0) | (down > 0.0) | (jerk > 0.0)
    a_lim, j_lim = _phase_limits(budget, vl, chain, prof, pieces, active, cols)
    tol = 1.0 + 1e-9
    ok = ~live | ((up <= a_lim * tol) & (down <= a_lim * tol) & (jerk <= j_lim * tol))
    fit = np.all(ok, axis=1) & _monotone(prof, None, cols)
    return fit, np.max(v_top, axis=1)


def solve_step(prof: PieceTable, rows: np.ndarray, d, v0, v1, a, j) -> np.ndarray:
    """Closed form of a piece whose top speed is its faster end: S-curve change, then cruise.

    Rising: change from v0 to v1 at once, cruise at v1; falling: cruise at v0, change at the
    end (what ruckig returns when v_max = max(v0, v1)).  Vectorised over the pieces.
    Returns the rows written, axis-major (38, r).
    """
    dv = v1 - v0
    sign = np.sign(dv)
    mag = np.abs(dv)
    long = mag * j >= a * a
    t_ramp = np.where(long, a / j, np.sqrt(mag / j))
    t_hold = np.where(long, mag / a - a / j, 0.0)
    t_cruise = np.maximum(d - 0.5 * (v0 + v1) * (2 * t_ramp + t_hold), 0.0) / np.maximum(v0, v1)
    zero = np.zeros_like(d)
    rising = dv > 0.0
    ts = [t_ramp, t_hold, t_ramp, t_cruise]
    js = [sign * j, zero, -sign * j, zero]
    order = [np.where(rising, x, y) for x, y in zip(ts + [zero] * 3, [t_cruise] + ts[:3] + [zero] * 3)]
    jerks = [np.where(rising, x, y) for x, y in zip(js + [zero] * 3, [zero] + js[:3] + [zero] * 3)]
    return _store(prof, rows, v0, order, jerks)


def _store(prof: PieceTable, rows: np.ndarray, v0: np.ndarray, t, jj) -> np.ndarray:
    """Integrate phases (durations t, jerks jj: 7 columns (r,) each) from (0, v0, 0) into
    ``prof`` rows; returns them axis-major (38, r)."""
    out = np.empty((PieceTable.WIDTH, v0.size))  # column-major while filling: contiguous writes
    p_k, v_k, a_k = 0.0, v0, 0.0
    out[14], out[22], out[30] = 0.0, v0, 0.0
    for k in range(7):
        tau, jk = t[k], jj[k]
        out[k], out[7 + k] = tau, jk
        a_n = a_k + jk * tau
        v_n = v_k + tau * (a_k + 0.5 * jk * tau)
        p_k = p_k + tau * (v_k + tau * (0.5 * a_k + jk * tau / 6.0))
        out[15 + k], out[23 + k], out[31 + k] = p_k, v_n, a_n
        v_k, a_k = v_n, a_n
    if _all_rows(prof, rows):  # a slice assignment is ~3x faster than a row scatter
        prof.buf[:] = out.T
    else:
        prof.buf[rows] = out.T
    return out


def _all_rows(prof: PieceTable, rows: np.ndarray) -> bool:
    """True if ``rows`` is 0, 1, ..., m-1 for the m rows of ``prof``."""
    m = prof.buf.shape[0]
    return rows.size == m and (m == 0 or np.array_equal(rows, np.arange(m)))


def _change_phases(dv, a, j):
    """Ramp and hold durations of a jerk-limited change of dv >= 0 with a = 0 at both ends."""
    with np.errstate(divide="ignore", invalid="ignore"):
        long = dv * j >= a * a
        t_ramp = np.where(long, a / j, np.sqrt(np.maximum(dv, 0.0) / j))
        t_hold = np.where(long, dv / a - a / j, 0.0)
    return t_ramp, np.maximum(t_hold, 0.0)


def _peak_distance(v0, v1, du, dd, a_up, a_down, j):
    """Distance of rising v0 -> v0 + du, then falling by dd to v1 (a = 0 at the three speeds),
    and its derivative by the peak speed.  The changes du, dd are passed, not the peak speed:
    near a plain step (peak ~ max(v0, v1)) vp - v would cancel to a few ulps, and the S-curve
    distance grows like sqrt(Δv), so it would jump by 1e-7 mm per ulp."""
    with np.errstate(divide="ignore", invalid="ignore"):
        short_up, short_dn = du * j <= a_up * a_up, dd * j <= a_down * a_down
        t_up = np.where(short_up, 2.0 * np.sqrt(du / j), du / a_up + a_up / j)
        t_dn = np.where(short_dn, 2.0 * np.sqrt(dd / j), dd / a_down + a_down / j)
        dt_up = np.where(short_up, 1.0 / np.sqrt(du * j), 1.0 / a_up)
        dt_dn = np.where(short_dn, 1.0 / np.sqrt(dd * j), 1.0 / a_down)
    up_mean, dn_mean = v0 + 0.5 * du, v1 + 0.5 * dd
    dist = up_mean * t_up + dn_mean * t_dn
    slope = 0.5 * (t_up + t_dn) + up_mean * dt_up + dn_mean * dt_dn
    return dist, slope


def _peak_distance_k(v0, v1, du, dd, j, a_up, a_down, a_up2, a_down2, a_up_j, a_down_j, inv_up, inv_down):
    """``_peak_distance`` with the terms that depend on the limits alone passed in (a_up²,
    a_down², a_up/j, a_down/j, 1/a_up, 1/a_down): the same expressions, the same numbers.

    Evaluated in place where it can be (``peak_changes`` calls it in every Newton iteration):
    each operation is the one ``_peak_distance`` does, in the same order (a product's operand
    order does not change its value).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        du_j, dd_j = du * j, dd * j
        short_up, short_dn = du_j <= a_up2, dd_j <= a_down2
        t_up, t_dn = du / a_up, dd / a_down
        t_up += a_up_j  # du / a_up + a_up / j
        t_dn += a_down_j
        root = np.divide(du, j)
        np.sqrt(root, out=root)
        root *= 2.0  # 2 sqrt(du / j)
        np.copyto(t_up, root, where=short_up)
        np.divide(dd, j, out=root)
        np.sqrt(root, out=root)
        root *= 2.0
        np.copyto(t_dn, root, where=short_dn)
        np.sqrt(du_j, out=du_j)
        np.divide(1.0, du_j, out=du_j)  # 1 / sqrt(du j)
        dt_up = np.where(short_up, du_j, inv_up)
        np.sqrt(dd_j, out=dd_j)
        np.divide(1.0, dd_j, out=dd_j)
        dt_dn = np.where(short_dn, dd_j, inv_down)
    up_mean, dn_mean = 0.5 * du, 0.5 * dd
    up_mean += v0  # v0 + 0.5 du
    dn_mean += v1
    dist = up_mean * t_up
    dist += np.multiply(dn_mean, t_dn, out=root)  # up_mean t_up + dn_mean t_dn
    slope = np.add(t_up, t_dn, out=t_up)
    slope *= 0.5
    slope += np.multiply(up_mean, dt_up, out=dt_up)
    slope += np.multiply(dn_mean, dt_dn, out=dt_dn)  # 0.5 (t_up + t_dn) + up_mean dt_up + dn_mean dt_dn
    return dist, slope


def _peak_changes(v0, v1, y):
    """(du, dd) for the peak max(v0, v1) + y²: exact y² on the faster end's side."""
    y2 = y * y
    gap = np.abs(v1 - v0)
    rising = v1 > v0
    return np.where(rising, y2 + gap, y2), np.where(rising, y2, y2 + gap)


def peak_changes(d, v0, v1, vmax, a_up, a_down, j, iterations: int = 60):
    """Rise du and fall dd (peak v0 + du = v1 + dd <= vmax) of the fastest peak whose rise
    and fall fit in d (vectorised).

    The distance grows with the peak.  In y = sqrt(peak - max(v0, v1)) it is smooth (the
    S-curve of the change on the faster end's side is a cubic in y) and convex, so Newton from
    vmax converges from above, quadratically; a step that leaves the bracket is replaced by
    bisection.  Stops at a distance within 1e-13 of d (the piece's cruise absorbs a shortfall,
    an excess is far below the end-position check).
    """
    v0, v1 = np.asarray(v0, dtype=float), np.asarray(v1, dtype=float)
    lo = np.maximum(v0, v1)
    y = np.sqrt(np.maximum(np.asarray(vmax, dtype=float) - lo, 0.0))
    du, dd = _peak_changes(v0, v1, y)
    d_top, _ = _peak_distance(v0, v1, du, dd, a_up, a_down, j)
    todo = np.flatnonzero(d_top > d)
    if todo.size == 0:
        return du, dd
    dist, w0, w1, au, ad, jj = (np.broadcast_to(x, v0.shape)[todo] for x in (d, v0, v1, a_up, a_down, j))
    y_t = y[todo]
    # the rows still iterating, compressed (no gathers per iteration): live indexes y_t
    live = np.arange(todo.size)
    yl, y_lo, y_hi = y_t.copy(), np.zeros_like(y_t), y_t.copy()
    # the per-row terms of _peak_changes/_peak_distance that do not depend on y, computed once
    # (the same expressions, so the same numbers as evaluating them in every iteration)
    c = [dist, w0, w1, jj, 1e-13 * dist, np.abs(w1 - w0), w1 > w0, au, ad, au * au, ad * ad, au / jj,
         ad / jj, 1.0 / au, 1.0 / ad]
    # rows that converged keep their y (``act`` False) and are compressed away only once a
    # quarter of the arrays is done: the rows still going see the same arithmetic either way
    act = None
    for _ in range(iterations):
        c_dist, c_w0, c_w1, c_jj, c_tol, gap, rising = c[:7]
        y2 = yl * yl
        y2_gap = y2 + gap
        cu, cd = np.where(rising, y2_gap, y2), np.where(rising, y2, y2_gap)
        f, fp = _peak_distance_k(c_w0, c_w1, cu, cd, c_jj, *c[7:])
        f -= c_dist
        below = f <= 0.0
        np.copyto(y_lo, yl, where=below)  # the bracket's own arrays (never shared): in place
        np.copyto(y_hi, yl, where=~below)
        going = (np.abs(f) > c_tol) & (y_hi - y_lo > 1e-15 * y_hi)
        if act is not None:
            going &= act
        n_going = int(np.count_nonzero(going))
        if n_going == 0:
            break
        if n_going < 0.75 * going.size:
            y_t[live] = yl  # the rows leaving keep their last y (written back only here and at the end)
            keep = np.flatnonzero(going)  # one search for the 21 arrays
            live, f, fp, yl, y_lo, y_hi = (np.take(x, keep) for x in (live, f, fp, yl, y_lo, y_hi))
            c = [np.take(x, keep) for x in c]
            act = None
        elif n_going < going.size:
            act = going
        with np.errstate(divide="ignore", invalid="ignore"):
            step = yl - f / (2.0 * yl * fp)  # dD/dy = dD/dpeak · 2y
            inside = (step > y_lo) & (step < y_hi)
            y_new = np.where(inside, step, 0.5 * (y_lo + y_hi))
        yl = y_new if act is None else np.where(act, y_new, yl)
    y_t[live] = yl
    du, dd = np.array(du), np.array(dd)
    du[todo], dd[todo] = _peak_changes(w0, w1, y_t)
    return du, dd


def solve_peak(prof: PieceTable, rows: np.ndarray, d, v0, v1, vmax, a_up, a_down, j):
    """Closed form of the time-optimal piece (0, v0, 0) -> (d, v1, 0): rise to the highest peak
    speed that fits (at most vmax), cruise there for what is left, fall (vectorised).

    With a = 0 at both ends and v0, v1 reachable from each other within d (the passes'
    promise), the optimal profile rises with +a_up at most and falls with -a_down at most, its
    acceleration crossing zero at the peak; the rise and the fall are then independent S-curve
    changes, and their distance grows with the peak speed, so the peak is a 1-D root
    (``peak_changes``).  The phases are ruckig's seven: +j, hold, -j | cruise | -j, hold, +j.
    Returns the rows written, axis-major (38, r) (None for no rows).
    """
    d = np.asarray(d, dtype=float)
    if d.size == 0:
        return None
    v0 = np.broadcast_to(np.asarray(v0, dtype=float), d.shape)
    v1 = np.broadcast_to(np.asarray(v1, dtype=float), d.shape)
    du, dd = peak_changes(d, v0, v1, vmax, a_up, a_down, j)
    r_up, h_up = _change_phases(du, a_up, j)
    r_dn, h_dn = _change_phases(dd, a_down, j)
    used, _ = _peak_distance(v0, v1, du, dd, a_up, a_down, j)
    peak = v0 + du
    with np.errstate(divide="ignore", invalid="ignore"):
        cruise = np.where(peak > 0.0, np.maximum(d - used, 0.0) / peak, 0.0)
    zero = np.zeros_like(d)
    jj = np.broadcast_to(np.asarray(j, dtype=float), d.shape)
    return _store(prof, rows, v0, [r_up, h_up, r_up, cruise, r_dn, h_dn, r_dn],
                  [jj, zero, -jj, zero, -jj, zero, jj])


def solve_piece(ruck: Ruckig1D, prof: PieceTable, rows: np.ndarray, d, v0, v1, vmax, a_up, a_down, j):
    """Time-optimal pieces (0, v0, 0) -> (d, v1, 0): closed form (``solve_peak``), ruckig for
    any row the closed form does not end exactly (a safety net).

    Returns the whole table axis-major (38, m) when ``rows`` are all its rows and the closed
    form solved every one (else None): ``_phase_use``/``_monotone`` read it instead of
    transposing the table again.
    """
    if rows.size == 0:
        return None
    cols = solve_peak(prof, rows, d, v0, v1, vmax, a_up, a_down, j)
    # rise and fall are monotone S-curves between speeds >= 0: the ends and durations decide
    sel = slice(None) if _all_rows(prof, rows) else rows
    if cols is not None:  # what solve_peak wrote into the rows, axis-major: contiguous columns
        t, p_end, v_end = cols[0:7], cols[21], cols[29]
    else:  # the buffer itself is checked (whatever wrote it)
        t, p_end, v_end = prof.t[sel].T, prof.p[sel, 7], prof.v[sel, 7]
    ok = np.abs(p_end - d) <= 1e-9 * np.maximum(d, 1.0)
    ok &= np.abs(v_end - v1) <= 1e-9 * np.maximum(np.maximum(v0, v1), 1.0)
    ok &= (np.minimum(np.minimum(np.minimum(t[0], t[1]), np.minimum(t[2], t[3])),
                      np.minimum(np.minimum(t[4], t[5]), t[6])) >= 0.0)
    ok &= np.minimum(v0, v1) >= 0.0
    bad = np.flatnonzero(~ok)
    if bad.size:
        ruck.solve(prof, rows[bad], *(np.broadcast_to(x, d.shape)[bad] for x in (d, v0, v1, vmax, a_up, a_down, j)))
        return None
    return cols if isinstance(sel, slice) else None


_WORTH = 1.02  # re-plan a piece only if a local budget is at least 2 % above the piece-wide one


def solve_local(ruck: Ruckig1D, vl: VelocityLimit, budget: PathBudget, chain: np.ndarray,
                prof: PieceTable, rows: np.ndarray, d, v, vmax, a, j, at: np.ndarray | None = None) -> np.ndarray:
    """Plan pieces ``rows``, then give each phase the budget of the samples it runs over.

    First with the piece-wide limits ``a``, ``j`` (the minima over the piece: always valid).
    The lowest budgets over the samples of the accelerating, the braking and the jerking
    phases are then often higher (a piece spans a slow curve and a straight stretch): the
    piece is re-planned with them and kept only if every phase of the new profile still fits
    the samples it runs over (``_fits``) and it is faster.

    Returns the top speed of each solved piece (rows ``rows``): the largest
    ``phase_top_speed``.  ``at``: the rows of ``prof`` to write the pieces ``rows`` to (default:
    the same numbers).
    """
    at = rows if at is None else at
    top = np.maximum(v[rows], v[rows + 1])
    step = (vmax[rows] <= top) & (top > 0.0)
    st = rows[step]
    b = solve_step(prof, at[step], d[st], v[st], v[st + 1], a[st], j[st])
    out_top = np.empty(rows.size)
    out_top[step] = np.max(_top_speed(b[0:7], b[7:14], b[22:29], b[23:30], b[30:37]), axis=0)
    not_step = ~step
    rows = rows[not_step]
    if rows.size == 0:
        return out_top
    # the pieces are solved in a table of their own (rows 0..r-1), copied into prof at the end
    d_r, v0_r, v1_r, vmax_r = d[rows], v[rows], v[rows + 1], vmax[rows]
    a0, j0 = a[rows], j[rows]
    loc = PieceTable(rows.size)
    every = np.arange(rows.size)
    loc_cols = solve_piece(ruck, loc, every, d_r, v0_r, v1_r, vmax_r, a0, a0, j0)
    v_top, up, down, jerk, live = _phase_use(loc, loc_cols)
    active = (up > 0.0) | (down > 0.0) | (jerk > 0.0)
    a_lim, j_lim = _phase_limits(budget, vl, chain, loc, rows, active, loc_cols)
    a_up = np.min(np.where(up > 0.0, a_lim, np.inf), axis=1)
    a_dn = np.min(np.where(down > 0.0, a_lim, np.inf), axis=1)
    cu = np.where(np.isfinite(a_up), np.maximum(a_up, a0), a0)
    cd = np.where(np.isfinite(a_dn), np.maximum(a_dn, a0), a0)
    cj = np.min(np.where(jerk > 0.0, j_lim, np.inf), axis=1)
    cj = np.where(np.isfinite(cj), np.maximum(cj, j0), j0)
    best = loc.t.sum(axis=1) if loc_cols is None else loc_cols[0:7].sum(axis=0)
    loc_top = np.max(v_top, axis=1)
    g = np.flatnonzero((cu > a0 * _WORTH) | (cd > a0 * _WORTH) | (cj > j0 * _WORTH))
    if g.size:
        cand = PieceTable(g.size)
        cand_cols = solve_piece(ruck, cand, np.arange(g.size), d_r[g], v0_r[g], v1_r[g], vmax_r[g], cu[g], cd[g],
                                cj[g])
        dur = cand.t.sum(axis=1) if cand_cols is None else cand_cols[0:7].sum(axis=0)
        fit, cand_top = _fits(budget, vl, chain, cand, rows[g], cols=cand_cols)
        good = fit & (dur < best[g])
        loc.buf[g[good]] = cand.buf[good]
        loc_top[g[good]] = cand_top[good]
    prof.buf[at[not_step]] = loc.buf
    out_top[not_step] = loc_top
    return out_top


def speed_at(prof: PieceTable, rows: np.ndarray, rel_mm: np.ndarray) -> np.ndarray:
    """Speed of piece ``rows`` at distances ``rel_mm`` from the piece start (vectorised)."""
    return state_at(prof, rows, rel_mm)[0]


def state_at(prof: PieceTable, rows: np.ndarray, rel_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Speed, acceleration and jerk (v, s̈, s⃛) of piece ``rows`` at distances ``rel_mm`` from
    the piece start (vectorised); at a phase boundary the phase that starts there.

    Finds the phase, then the time in it: exact for constant-acceleration phases, safeguarded
    Newton (bisection fallback) on the cubic s(τ) for jerk phases, started from the
    constant-acceleration time.
    """
    # flat offsets into the (m, 38) buffer: row r's column c is r·38 + c (one gather per value)
    flat = np.ascontiguousarray(prof.buf).ravel()
    base = rows * prof.buf.shape[1]
    k = (np.take(flat, base + 15) <= rel_mm).astype(np.int64)  # phases starting at or before rel
    for col in range(16, 21):
        k += np.take(flat, base + col) <= rel_mm
    at = base + k
    p0 = np.take(flat, at + 14)
    v0, a0, jk, tk = np.take(flat, at + 22), np.take(flat, at + 30), np.take(flat, at + 7), np.take(flat, at)
    x = np.maximum(rel_mm - p0, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.maximum(v0 * v0 + 2.0 * a0 * x, 0.0))
        tau = np.where(v0 + root > 0.0, 2.0 * x / (v0 + root), 0.0)  # exact when j = 0
    tau = np.minimum(tau, tk)
    cubic = np.flatnonzero(jk != 0.0)
    if cubic.size:
        tau[cubic] = _cubic_time(p0[cubic], v0[cubic], a0[cubic], jk[cubic], tk[cubic], rel_mm[cubic],
                                 tau[cubic])
    return v0 + tau * (a0 + 0.5 * jk * tau), a0 + jk * tau, jk


def _cubic_time(p0, v0, a0, j, t_end, target, start=None):
    """τ in [0, t_end] with p0 + v0·τ + a0·τ²/2 + j·τ³/6 = target (s(τ) non-decreasing).

    Safeguarded Newton from ``start`` (default: the middle); rows leave the iteration as they
    converge (|residual| <= 1e-13 of the distance scale).
    """
    span = np.maximum(np.abs(target) + np.abs(p0), 1.0)
    tau = 0.5 * t_end if start is None else np.clip(start, 0.0, t_end)
    tau = np.array(tau, dtype=float)
    # the rows still iterating, compressed (no gathers from the full arrays per iteration)
    live = np.arange(target.size)
    c = [p0, v0, a0, j, target, 1e-13 * span, np.zeros_like(target), np.array(t_end, dtype=float)]
    tl = tau.copy()
    for _ in range(60):
        p0l, v0l, a0l, jl, tg, tol, lo, hi = c
        f = p0l + tl * (v0l + tl * (0.5 * a0l + jl * tl / 6.0)) - tg
        going = np.abs(f) > tol
        if not np.any(going):
            break
        if not np.all(going):
            keep = np.flatnonzero(going)  # one search for the 11 arrays
            live, tl, f = np.take(live, keep), np.take(tl, keep), np.take(f, keep)
            c = [np.take(x, keep) for x in c]
            p0l, v0l, a0l, jl, tg, tol, lo, hi = c
        lo = np.where(f <= 0.0, tl, lo)
        hi = np.where(f >= 0.0, tl, hi)
        c[6], c[7] = lo, hi
        fp = v0l + tl * (a0l + 0.5 * jl * tl)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = tl - f / fp
        tl = np.where((step > lo) & (step < hi), step, 0.5 * (lo + hi))
        tau[live] = tl
    return tau


def _monotone(prof: PieceTable, rows: np.ndarray, cols: np.ndarray | None = None) -> np.ndarray:
    """Per piece: never reverses (v >= 0) and ends at its target distance."""
    # axis-major: contiguous (7, r) phase columns
    b = prof.axis_major(cols) if rows is None else transposed(_sel(prof, rows))
    t, j = b[0:7], b[7:14]
    v0, a0 = b[22:29], b[30:37]
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(j != 0.0, -a0 / j, 0.0)
    inside = (tau > 0.0) & (tau < t)
    v_ext = np.where(inside, v0 + tau * (a0 + 0.5 * j * tau), np.inf)
    v_min = np.minimum(np.min(b[22:30], axis=0), np.min(v_ext, axis=0))
    return v_min >= -1e-6


def check_monotone(prof: PieceTable, d: np.ndarray) -> None:
    """Every piece must move forward only and end where it should (the passes' promise)."""
    end_err = np.abs(prof.p[:, 7] - d)
    bad = ~_monotone(prof, None) | (end_err > 1e-7 * np.maximum(d, 1.0))
    if np.any(bad):
        k = int(np.argmax(bad))
        raise PlannerInternalError(f"a planned piece reverses or misses its end (end error {end_err[k]:.3g} mm)",
                                   piece=k)


