r"""SOFT feed planner: VelocityLimit -> FeedPlan pieces (jerk-limited motion along s, ruckig 1-D).

Design: critical points at the minima of v_lim, S-curve passes over them, one time-optimal
jerk-limited profile between each pair, refined where a profile crosses v_lim.

    v ^
      |  v_lim ...................... feed ......        .............
      |       .    ______________________       .      .
      |      .   /                         \      .   .   ________
      |     .  /    acceleration carried     \     . . /          \
      |    . /      across block joints        \____*_/             \
      |   ./                            critical point (a = 0)       \
      *--+----+----+----+----+----+----+----+----+----+----+----+-----*--> s
      0   block joints are not critical points                        L

Rules
-----
1. Critical points are where the plan must slow down on its own: both ends and every stop
   (v = 0), and every local minimum of v_lim (both ends of a minimum plateau).  Each is a
   state (s_c, v_c, a = 0): at the bottom of a dip the optimal motion has zero path
   acceleration.  Block joints are *not* critical points, so the acceleration carries across
   them (forcing a = 0 at every joint is measured 2× too slow on 0.16 mm blocks).
2. A piece between consecutive critical points gets the 1-D limits a = min a_path and
   j = min j_path over the piece (valid anywhere in it) and v_max = max v_lim over it.
3. Backward pass (grbl's reverse pass in S-curve form): v_k <= R(v_k+1, d_k), where R(v, d) is
   the largest speed from which a jerk-limited change with a = 0 at both ends reaches v within
   d (closed form, ``scurve.py``); forward pass likewise from v_k-1.  After both passes every
   piece is reachable, so its time-optimal profile from (0, v_k, 0) to (d_k, v_k+1, 0) neither
   overshoots nor reverses (checked on every piece).  The passes are vectorised: a Jacobi
   sweep re-checks only the pieces next to a point that was lowered.
4. First round only: critical points that the passes lowered (their own minimum is not what
   binds them) are dropped, so braking through a row of knees is one profile instead of a
   staircase of a = 0 steps.  Rule 6 brings a point back if the profile then violates it.
5. Each piece is solved in closed form (``pieces.py``): a step when its top speed is its
   faster end, else rise-cruise-fall to the highest peak that fits (ruckig 1-DoF only as a
   safety net); then re-planned with the lowest budgets over the samples its accelerating,
   braking and jerking phases really run over (often higher than the piece-wide minimum),
   kept only if every phase fits.
6. Check: each new piece is evaluated at the samples inside it (s -> t by safeguarded Newton
   on the cubic s(t)).  Where v(s) > v_lim(s), the worst sample of the piece becomes a
   permanent critical point (v_lim there, a = 0), and so does every violating sample on a
   gentle stretch of v_lim (where an a = 0 step to each neighbour needs at most half the
   sample spacing): there a staircase of tiny steps hugs v_lim in one round, while on steep
   stretches bisection finds the few points needed (a staircase there would brake far too
   slowly).  In the exact mode the axis check (``axis_check.py``) first judges the exact axis
   sums of the new pieces at their curved samples and inner phase boundaries and lowers
   v_lim, A and J where an axis is above its limit; the lowered samples then violate v_lim
   (or their pieces are marked for solving again), so this rule re-plans them.  Rules 2-5
   rerun for the pieces whose end states or limits changed.  A piece between adjacent samples
   has nothing inside to violate, so the refinement ends; after ``_ROUNDS_SPARSE`` rounds all
   violating samples are inserted at once, which bounds the number of rounds.
7. The phases are flattened into the FeedPlan's constant-jerk pieces; nothing is done per IPO
   cycle.

Cost: O(N) numpy per round, no Python loop over pieces.  A straight program of 100k short
blocks has two critical points and plans in a few passes; a CAM polyline with a knee at every
joint (one critical point per block) plans 100k blocks at ~1200× real time (benchmark).
"""

from __future__ import annotations

import numpy as np

from controller.planner.axis_check import AxisCheck, WorkingLimit
from controller.planner.budget import PathBudget, transposed
from controller.planner.pieces import (
    PieceTable,
    Ruckig1D,
    check_monotone,
    phase_top_speed,
    range_reduce,
    solve_local,
    speed_at,
    state_at,
)
from controller.planner.scurve import scurve_distance_mm, scurve_reachable_speed_mm_s
from controller.planner.types import PlannerInternalError, VelocityLimit

_ROUNDS_SPARSE = 30  # after this many rounds every violating sample is inserted at once
_ROUNDS_MAX = 200
_D_MARGIN = 1.0 - 1e-9  # the passes keep a hair of distance in hand for ruckig's numerics
_V_TOL_REL = 1e-7
_V_TOL_ABS = 1e-7  # mm/s


def initial_critical_points(v_mm_s: np.ndarray) -> np.ndarray:
    """Indices of both ends and of every local minimum of v_lim (both ends of a plateau)."""
    n = v_mm_s.size
    change = np.flatnonzero(np.diff(v_mm_s) != 0.0)
    run_start = np.concatenate([[0], change + 1])
    run_end = np.concatenate([change, [n - 1]])
    rv = v_mm_s[run_start]
    left_higher = np.concatenate([[True], rv[:-1] > rv[1:]])
    right_higher = np.concatenate([rv[1:] > rv[:-1], [True]])
    is_min = left_higher & right_higher
    mark = np.zeros(n, dtype=bool)
    mark[[0, n - 1]] = True
    mark[run_start[is_min]] = True
    mark[run_end[is_min]] = True
    return np.flatnonzero(mark)


def _union(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sorted union of two index sets in [0, n) (np.union1d by a mask: O(n), no sort)."""
    mark = np.zeros(n, dtype=bool)
    mark[a] = True
    mark[b] = True
    return np.flatnonzero(mark)


def _match(n: int, chain: np.ndarray, old_chain: np.ndarray,
           dirty: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(same, src) per piece of ``chain``: True where the piece is a piece of ``old_chain`` (both
    ends consecutive there) and holds none of the ``dirty`` samples (whose limits changed), and
    its position in the old chain (0 where not)."""
    where = np.full(n, -1, dtype=np.int64)  # sample -> its position in the old chain
    where[old_chain] = np.arange(old_chain.size)
    pos = where[chain]
    same = (pos[:-1] >= 0) & (pos[1:] == pos[:-1] + 1)
    if dirty is not None and dirty.size:
        piece = np.clip(np.searchsorted(chain, dirty, side="right") - 1, 0, same.size - 1)
        same[piece] = False
        on_point = np.flatnonzero(chain[np.minimum(piece, chain.size - 1)] == dirty)
        same[np.maximum(piece[on_point] - 1, 0)] = False  # a chain point ends the piece before it too
    return same, np.maximum(pos[:-1], 0)


def _piece_limits(vl: VelocityLimit, chain: np.ndarray, match=None, old=None, filled=None):
    """Per piece between chain points: distance, a, j (min over the piece), v_max (max).

    Given ``match`` (``_match`` of the previous chain) and the previous result ``old``
    (d, a, j, vmax), the pieces of the previous chain are copied and only the new ones reduced.
    ``filled``: ``_filled(vl)`` if already made (reused across the rounds).
    """
    lo, hi = chain[:-1], chain[1:]
    a_f, j_f, v_f = _filled(vl) if filled is None else filled
    if match is None:
        a = range_reduce(np.minimum, vl.a_path_mm_s2, lo, hi, np.inf, a_f)
        j = range_reduce(np.minimum, vl.j_path_mm_s3, lo, hi, np.inf, j_f)
        vmax = range_reduce(np.maximum, vl.v_mm_s, lo, hi, 0.0, v_f)
        vmax = np.where(*_vmax_fill(vl, vmax))
        return vl.s_mm[hi] - vl.s_mm[lo], a, j, vmax
    same, src = match
    new = np.flatnonzero(~same)
    _, a_old, j_old, vmax_old = old
    a, j, vmax = np.take(a_old, src), np.take(j_old, src), np.take(vmax_old, src)
    if new.size:
        lo_n, hi_n = lo[new], hi[new]
        a[new] = range_reduce(np.minimum, vl.a_path_mm_s2, lo_n, hi_n, np.inf, a_f)
        j[new] = range_reduce(np.minimum, vl.j_path_mm_s3, lo_n, hi_n, np.inf, j_f)
        vmax[new] = np.where(*_vmax_fill(vl, range_reduce(np.maximum, vl.v_mm_s, lo_n, hi_n, 0.0, v_f)))
    return vl.s_mm[hi] - vl.s_mm[lo], a, j, vmax


def _filled(vl: VelocityLimit) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """a_path, j_path and v_lim with ``_piece_limits``' fill values appended (for ``range_reduce``)."""
    return np.append(vl.a_path_mm_s2, np.inf), np.append(vl.j_path_mm_s3, np.inf), np.append(vl.v_mm_s, 0.0)


def _vmax_fill(vl: VelocityLimit, vmax: np.ndarray):
    """(condition, value, fallback) for np.where: a piece without any speed gets the top speed."""
    return vmax > 0.0, vmax, max(float(np.max(vl.v_mm_s)), 1.0)


def s_curve_passes(cap: np.ndarray, d: np.ndarray, a: np.ndarray, j: np.ndarray, match=None,
                   memo=None, out_memo: list | None = None) -> np.ndarray:
    """Backward and forward passes over points with caps (m+1,) and pieces (m,) (rule 3).

    The first sweep of each pass evaluates every piece; a piece of the previous round's chain
    (``match``) whose input speed is the same as there reuses that round's result (``memo``, as
    appended to ``out_memo``: per pass the first sweep's input speeds and reachable speeds).
    The reachable speed is evaluated element by element, so this gives the same numbers.
    """
    v = cap.astype(float).copy()
    dd = d * _D_MARGIN
    m = d.size
    for pass_no, (nxt, prev) in enumerate(((1, 0), (0, 1))):  # backward: point k from k+1; forward: k+1 from k
        pieces = np.arange(m)
        first = True
        while pieces.size:
            target = pieces + prev
            if first:
                v_in = v[nxt:nxt + m].copy()
                reach = _first_sweep(v_in, dd, a, j, match, None if memo is None else memo[pass_no])
                if out_memo is not None:
                    out_memo.append((v_in, reach))
                first = False
            else:
                reach = scurve_reachable_speed_mm_s(v[pieces + nxt], dd[pieces], a[pieces], j[pieces])
            lower = reach < v[target]
            v[target[lower]] = reach[lower]
            moved = target[lower]
            pieces = moved - 1 if nxt == 1 else moved
            pieces = pieces[(pieces >= 0) & (pieces < d.size)]
    return v


def _first_sweep(v_in, dd, a, j, match, memo) -> np.ndarray:
    """Reachable speeds of every piece from ``v_in``, reused from ``memo`` where it applies."""
    if memo is None or match is None:
        return scurve_reachable_speed_mm_s(v_in, dd, a, j)
    same, src = match
    old_in, old_reach = memo
    reuse = same & (np.take(old_in, src) == v_in)
    reach = np.take(old_reach, src)
    todo = np.flatnonzero(~reuse)
    if todo.size:
        reach[todo] = scurve_reachable_speed_mm_s(v_in[todo], dd[todo], a[todo], j[todo])
    return reach


def _gentle_steps(vl: VelocityLimit) -> np.ndarray:
    """Per sample interval (N-1,): v_lim changes by a step the a = 0 staircase takes easily.

    True where the S-curve between the two samples' v_lim needs at most half the interval.
    """
    a = np.minimum(vl.a_path_mm_s2[:-1], vl.a_path_mm_s2[1:])
    j = np.minimum(vl.j_path_mm_s3[:-1], vl.j_path_mm_s3[1:])
    need = scurve_distance_mm(vl.v_mm_s[:-1], vl.v_mm_s[1:], a, j)
    return need <= 0.5 * np.diff(vl.s_mm)


def _violations(vl: VelocityLimit, chain: np.ndarray, prof: PieceTable, rows: np.ndarray,
                gentle: np.ndarray, dense: bool = False, top: np.ndarray | None = None,
                at: np.ndarray | None = None) -> np.ndarray:
    """Samples to insert as critical points where the plan is faster than v_lim (rule 6).

    Per violating piece its worst sample, plus every violating sample on a gentle stretch of
    v_lim (both neighbouring steps gentle), where a staircase of a = 0 steps can hug v_lim;
    with ``dense`` every violating sample.  ``top``: the rows' top speeds (the largest
    ``phase_top_speed``) if known (``solve_local`` returns them).  ``at``: the rows of ``prof``
    holding the pieces ``rows`` (default: the same numbers).
    """
    at = rows if at is None else at
    lo, hi = chain[rows], chain[rows + 1]
    counts = hi - lo - 1
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    owner = np.repeat(np.arange(rows.size), counts)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    q = lo[owner] + 1 + (np.arange(total) - first[owner])
    v_lim = vl.v_mm_s[q]
    # only samples whose v_lim is below the piece's top speed can be violated
    if top is None:
        top = np.max(phase_top_speed(prof, at), axis=1)
    maybe = np.flatnonzero(v_lim < top[owner])
    owner, q, v_lim = owner[maybe], q[maybe], v_lim[maybe]
    if q.size == 0:
        return np.zeros(0, dtype=np.int64)
    v_plan = speed_at(prof, at[owner], vl.s_mm[q] - vl.s_mm[lo[owner]])
    excess = v_plan - v_lim - (_V_TOL_REL * v_lim + _V_TOL_ABS)
    bad = excess > 0.0
    if not np.any(bad):
        return np.zeros(0, dtype=np.int64)
    ratio = np.where(bad, excess / np.maximum(v_lim, 1e-9), -np.inf)
    worst = _last_max_per_run(owner, ratio)
    worst = worst[bad[worst]]
    easy = bad & ((gentle[q - 1] & gentle[q]) | dense)
    return _union(vl.s_mm.size, q[worst], q[easy])


def _last_max_per_run(owner: np.ndarray, ratio: np.ndarray) -> np.ndarray:
    """Per run of equal ``owner`` (non-decreasing, as ``_violations`` builds it): the index of
    the largest ``ratio`` (no NaN), the last one of equals; in run order.

    What the last element of each run of ``np.lexsort((ratio, owner))`` is (a stable sort), by
    two reductions instead of a sort.
    """
    n = owner.size
    starts = np.flatnonzero(np.concatenate([[True], owner[1:] != owner[:-1]]))
    run_max = np.maximum.reduceat(ratio, starts)
    lengths = np.diff(np.append(starts, n))
    at_max = ratio == np.repeat(run_max, lengths)
    return np.maximum.reduceat(np.where(at_max, np.arange(n), -1), starts)


def _axis_check(check: AxisCheck, work: WorkingLimit, chain: np.ndarray, prof: PieceTable, rows: np.ndarray,
                at: np.ndarray) -> np.ndarray:
    """The exact axis check of the pieces ``rows`` (rows ``at`` of ``prof``) that touch a
    curved sample: at their curved samples (both chain points included) and at their inner
    phase boundaries, where |s̈| peaks (with the jerk of the phases on both sides, the geometry
    linear between the samples, judged for both samples around); returns the samples whose
    limits were lowered."""
    s = work.s_mm
    lo, hi = chain[rows], chain[rows + 1]
    curved_before = np.concatenate([[0], np.cumsum(check.curved)])
    touch = np.flatnonzero(curved_before[hi + 1] > curved_before[lo])
    if touch.size == 0:
        return touch
    lo, hi, rows_t = lo[touch], hi[touch], at[touch]
    counts = hi - lo + 1
    owner = np.repeat(np.arange(touch.size), counts)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    q = lo[owner] + (np.arange(owner.size) - first[owner])
    keep = np.flatnonzero(check.curved[q])
    owner, q = owner[keep], q[keep]
    v, a, j = state_at(prof, rows_t[owner], s[q] - s[lo[owner]])
    lowered = [check.tighten(q, v, a, j)]
    # inner phase boundaries 1..6 of each row: position, speed, acceleration, jerk on both sides
    b = prof.buf[rows_t]
    live = b[:, 1:7] > 0.0  # the phase starting there runs (the one ending there: b[:, 0:6] > 0)
    pos = s[lo][:, None] + b[:, 15:21]
    sel = np.flatnonzero(((b[:, 0:6] > 0.0) | live).ravel())
    if sel.size:
        p_b = pos.ravel()[sel]
        v_b, a_b = b[:, 23:29].ravel()[sel], b[:, 31:37].ravel()[sel]
        j_in, j_out = b[:, 7:13].ravel()[sel], b[:, 8:14].ravel()[sel]
        k = np.clip(np.searchsorted(s, p_b, side="right") - 1, 0, s.size - 2)
        w = np.clip((p_b - s[k]) / (s[k + 1] - s[k]), 0.0, 1.0)
        near = check.curved[k] | check.curved[k + 1]
        k, w, v_b, a_b, j_in, j_out = (x[near] for x in (k, w, v_b, a_b, j_in, j_out))
        tkq = check.geo.between(k, w)
        jerk = np.where(np.abs(j_in) > np.abs(j_out), j_in, j_out)
        for side in (k, k + 1):
            lowered.append(check.tighten(side, v_b, a_b, jerk, tkq))
        # both signs of the jerk step matter (they add to or cancel the curvature terms)
        other = np.where(np.abs(j_in) > np.abs(j_out), j_out, j_in)
        for side in (k, k + 1):
            lowered.append(check.tighten(side, v_b, a_b, other, tkq))
    return np.unique(np.concatenate(lowered))


def plan_soft(vl: VelocityLimit, budget: PathBudget, check_axes=None) -> tuple:
    """Plan jerk-limited motion under v_lim (rules 1-6).

    Parameters
    ----------
    vl : VelocityLimit
        The velocity-limit curve with the path acceleration and jerk limits.
    budget : PathBudget
        The path limits A, J per sample (the VelocityLimit's), to give each phase the budget
        of the samples it runs over; the exact mode lowers them.
    check_axes : callable, optional
        The exact mode: ``check_axes(v_lim, reason, axis)`` -> an ``AxisCheck`` on these
        writable arrays (rule 6 then also judges the axis sums).

    Returns
    -------
    t0_s, s0_mm, v0_mm_s, a0_mm_s2, j_mm_s3, duration_s : ndarray, shape (P,)
        Constant-jerk pieces in time order.
    limit : VelocityLimit
        The velocity limit the plan keeps (``vl``, lowered by the axis check where it acted).
    """
    work = WorkingLimit(vl, budget)
    check = None if check_axes is None else check_axes(work.v_mm_s, work.reason, work.axis)
    if check is not None and not check.any_curved():
        check = None
    vl = work
    ruck = Ruckig1D()
    gentle = _gentle_steps(vl)
    chain = initial_critical_points(vl.v_mm_s)
    filled = _filled(vl)
    lims = _piece_limits(vl, chain, filled=filled)
    d, a, j, _ = lims
    memo: list = []
    v = s_curve_passes(vl.v_mm_s[chain], d, a, j, out_memo=memo)
    keep = (v >= vl.v_mm_s[chain]) | (vl.v_mm_s[chain] <= 0.0)
    keep[[0, -1]] = True
    lims_chain, chain = chain, chain[keep]
    old_chain, old_v = np.zeros(0, dtype=np.int64), np.zeros(0)
    tables = _RoundTables()
    dirty = None
    try:
        for round_no in range(_ROUNDS_MAX):
            match = _match(vl.s_mm.size, chain, lims_chain, dirty)  # pieces of the previous chain
            lims = _piece_limits(vl, chain, match, lims, filled)
            lims_chain = chain
            d, a, j, vmax = lims
            old_memo, memo = memo, []
            v = s_curve_passes(vl.v_mm_s[chain], d, a, j, match, old_memo, memo)
            # match compares with the previous round's chain (old_chain, once there is one)
            src, fresh = _carry_over(vl.s_mm.size, chain, v, old_chain, old_v, tables.size, match)
            tab, at = PieceTable(fresh.size), np.arange(fresh.size)  # the fresh pieces' own table
            top = solve_local(ruck, vl, budget, chain, tab, fresh, d, v, vmax, a, j, at=at)
            tables.advance(chain.size - 1, src, fresh, tab)
            if check is not None and round_no == _ROUNDS_SPARSE:  # arcs too may slow down from here on
                check.hold_speed = np.zeros_like(check.hold_speed)
            dirty = None if check is None else _axis_check(check, work, chain, tab, fresh, at)
            if dirty is not None and dirty.size:  # limits lowered: the tables derived from them too
                filled, gentle = _filled(vl), _gentle_steps(vl)
            inserts = _violations(vl, chain, tab, fresh, gentle, dense=round_no >= _ROUNDS_SPARSE, top=top, at=at)
            old_chain, old_v = chain, v
            if inserts.size == 0 and (dirty is None or dirty.size == 0):
                break
            chain = _union(vl.s_mm.size, chain, inserts)
        else:
            where = inserts if inserts.size else dirty
            raise PlannerInternalError("SOFT planner: refinement did not converge",
                                       s_mm=float(vl.s_mm[where[0]]) if where.size else None)
        prof = tables.assemble()  # axis-major from here on
        check_monotone(prof, d)
    except PlannerInternalError as exc:
        if exc.s_mm is None and exc.piece is not None:  # piece k starts at critical point k
            exc.s_mm = float(vl.s_mm[chain[min(exc.piece, chain.size - 1)]])
        raise
    return (*_flatten(vl, chain, prof), work.limit())


def _carry_over(n: int, chain, v, old_chain, old_v, old_m: int, match=None) -> tuple[np.ndarray | None, np.ndarray]:
    """(src, fresh): per piece of the new chain its piece in the previous round's chain (valid
    where the piece is carried over unchanged; None in the first round), and the pieces that
    need solving (the others).  ``old_m``: the previous chain's piece count.

    ``match``: ``_match(n, chain, old_chain)`` if already made."""
    m = chain.size - 1
    if old_chain.size < 2:
        return None, np.arange(m)
    if match is not None:
        same_piece, src = match
        end = np.minimum(src + 1, old_v.size - 1)  # a piece of the old chain ends at src + 1
        same = same_piece & (np.take(old_v, src) == v[:-1]) & (np.take(old_v, end) == v[1:])
        return np.minimum(src, old_m - 1), np.flatnonzero(~same)
    where = np.full(n, -1, dtype=np.int64)  # sample -> its position in the old chain
    where[old_chain] = np.arange(old_chain.size)
    pos = where[chain]
    known = pos >= 0
    same_v = known & (old_v[np.maximum(pos, 0)] == v)
    same = same_v[:-1] & same_v[1:] & (pos[1:] == pos[:-1] + 1)
    return np.minimum(np.maximum(pos[:-1], 0), old_m - 1), np.flatnonzero(~same)


class _RoundTables:
    """The pieces of the current chain as rows of the tables the rounds solved them in.

    Each round solves only its fresh pieces, into a table of their own; a piece carried over
    keeps pointing at the row that holds it, so no round copies the whole table (the rows are
    gathered once, by ``assemble``, with the very values the rounds wrote).
    """

    def __init__(self):
        self.tables: list[PieceTable] = []
        self.table = np.zeros(0, dtype=np.int64)  # per piece: which table
        self.row = np.zeros(0, dtype=np.int64)  # per piece: its row there

    @property
    def size(self) -> int:
        """Pieces of the current chain."""
        return self.row.size

    def advance(self, m: int, src: np.ndarray | None, fresh: np.ndarray, tab: PieceTable) -> None:
        """The next chain's m pieces: ``src`` (``_carry_over``) for the carried ones, rows of
        ``tab`` for the ``fresh`` ones."""
        t_id = len(self.tables)
        self.tables.append(tab)
        if src is None:
            table, row = np.zeros(m, dtype=np.int64), np.zeros(m, dtype=np.int64)
        else:
            table, row = np.take(self.table, src), np.take(self.row, src)
        table[fresh] = t_id
        row[fresh] = np.arange(fresh.size)
        self.table, self.row = table, row

    def assemble(self, block_rows: int = 2048) -> PieceTable:
        """The current chain's pieces as one table (rows in chain order), stored axis-major.

        The rows are gathered and transposed block by block straight into the (38, m) array
        (``PieceTable.axis_major``), so the only large allocation is that array (a fresh page
        costs more than the copy here); ``buf`` is its transposed view.
        """
        m = self.size
        cols = np.empty((PieceTable.WIDTH, m))
        for t_id, tab in enumerate(self.tables):
            sel = np.flatnonzero(self.table == t_id)
            rows = np.take(self.row, sel)
            for i in range(0, sel.size, block_rows):
                cols[:, sel[i:i + block_rows]] = np.take(tab.buf, rows[i:i + block_rows], axis=0).T
        return PieceTable(m, cols.T, cols=cols)


def _flatten(vl: VelocityLimit, chain: np.ndarray, prof: PieceTable):
    """ruckig phases -> time-ordered constant-jerk pieces (zero-length phases removed)."""
    # the kept phases in time order (row-major (m, 7)) as offsets into the axis-major table:
    # row r's phase k of the column block c is (c + k)·m + r, so each value is one gather that
    # stays within its block (no strided copy of every phase, then a mask)
    cols = prof.axis_major()
    m = cols.shape[1]
    keep = np.flatnonzero(transposed(cols[0:7] > 0.0))
    row = keep // 7
    at = (keep - 7 * row) * m + row  # in the t block
    flat = cols.ravel()
    dur = np.take(flat, at)
    s0 = np.take(vl.s_mm[chain[:-1]], row) + np.take(flat, at + 14 * m)  # piece start + phase start
    v0 = np.take(flat, at + 22 * m)
    a0 = np.take(flat, at + 30 * m)
    jj = np.take(flat, at + 7 * m)
    t0 = np.concatenate([[0.0], np.cumsum(dur)[:-1]])
    return t0, s0, v0, a0, jj, dur
