"""Independent jerk-limited time-optimal reference: the yardstick of issue 13 ("Optimality").

The fastest rest-to-rest traversal of a path r(s) under the exact per-axis limits, computed
without any of the planner's code (only the path stage's r(s), T, K and the machine model).
It is a benchmark tool, not part of the product.

Formulation
-----------
The unknown is b(s) = v² on an arc-length grid s_0 < ... < s_N (nominal spacing ``grid_mm``).
Between two nodes b is linear in s, so the path acceleration s̈ = b'/2 is constant on each
interval (u_k = (b_k+1 − b_k)/(2·h_k)) and the interval takes exactly 2·h_k/(√b_k + √b_k+1):
the cycle time is T = Σ 2·h_k/(√b_k + √b_k+1), and s(t) is piecewise quadratic in t.

For each axis i (T, K = dr/ds, d²r/ds² at the interval midpoints m_k):

    velocity      b·T_i² ≤ v_i²,  b ≤ F²                at the nodes (simple bounds)
    acceleration  |A_ik| ≤ a_i,   A_ik = T_i·u_k + K_i·(b_k + b_k+1)/2        (linear in b)
    jerk          |A_ik − A_i,k−1| ≤ j_i·Δt_k                                 (node k)
    path jerk     |u_k − u_k−1| ≤ J·Δt_k                                       (MD20600)
    rest          b = 0 at both ends and at every stop (knee, exact stop, dwell, G0/G1 change)
                  with zero acceleration there: |A_i| ≤ j_i·Δt and |u| ≤ J·Δt on each adjacent
                  interval, Δt the time from the rest to that interval's midpoint

where Δt_k = h_k−1/(√b_k + √b_m,k−1) + h_k/(√b_k + √b_m,k) is the exact time between the two
midpoints (b_m the midpoint values).  The jerk rows are the difference form of
|T_i·b''/2 + 1.5·K_i·b' + Q_i·b|·√b ≤ j_i (the derivative of A along s is that expression);
the difference form also sees a curvature jump between two nodes (the continuous form with Q
would miss it).  Chord-error and look-ahead rules are controller rules, not machine limits: they
are not part of the reference.

Solution: sequential linear programs (convex-concave procedure)
-----------------------------------------------------------------
Δt_k is a convex function of (b_k−1, b_k, b_k+1) (a sum of h/(√x + √y)).  Each LP replaces the
rhs j·Δt_k(b) by its tangent at the last iterate b̂, which lies *below* it everywhere, so every
LP solution meets the exact (non-linearised) jerk rows, and b̂ is feasible for the next LP: no
damping is needed (the issue's rhs j/√b̂ is exact only at b = b̂ and needs damping).

Objective.  The first LP (velocity and acceleration rows only) maximises ∫v² ds = Σ h̄_k·b_k,
the classical TOPP objective, whose optimum is also time-optimal without jerk rows.  With jerk
rows Σ h̄·b is a poor proxy: the jerk allowance grows like 1/√b, and the LP parks nodes of small
weight (the graded ones near rests) at almost zero speed to buy jerk for their neighbours
(measured: a 34× path-jerk excess on 1 ms samples).  So every later LP minimises the cycle time
linearised at b̂ (weights −∂T/∂b_k), and a line search on the segment b̂ → b_LP (all of it
feasible; T is convex in b) takes its best point: T never increases on a grid.  scipy
``linprog`` (HiGHS) solves each LP, rows scaled to their limit; the steps on one grid stop when
T changes by less than ``rtol``.

Grid, rests and the check period.  The trajectory the LP stands for has a constant path
acceleration on each interval, i.e. acceleration steps at the nodes; finite differences over
τ = 1 ms see those steps averaged, faithfully only if each interval lasts well under τ
(measured on the sine path: intervals up to τ/2 give 1 ms path-jerk ratios up to 1.005, up to
τ/4 1.0003, the time moves by 2e-6).  So, with Δ = ``max_interval_s`` (τ/4):

* near each rest the nodes follow the jerk-limited start s = J·(n·4Δ)³/6 (J the smallest jerk
  limit) until their spacing reaches the uniform one: a 0.05 mm interval from rest would take
  ~18 ms with its acceleration switched on as one step.  This is how b → 0 is handled: no floor
  on b̂ (it would cost time at every stop), the exact Δt handles small b, and the only floor
  is a numerical guard (``B_GUARD_MM2_S2``, 1 µm/s) for the tangent's division;
* elsewhere the grid is uniform between rests and element boundaries, at most ``grid_mm`` and
  at most the distance 0.8·F·4Δ (F the feed cap);
* the LP steps run first on such a grid for 4Δ, then on one for Δ (split further where the
  coarse solution would take longer than Δ per interval); after the steps on a grid converge,
  intervals that still take too long are split and the steps repeated (``refinements``).

Self-check: :func:`self_check` samples s(t) every τ = 1 ms and differentiates r(s(t)) by
backward differences (as the IPO limit checks do); ``ReferenceResult.check`` holds the largest
ratio to each limit (1.0 = at the limit).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

from controller.path import Path
from machine_models import MachineModel, load_machine

#: Numerical guard on the linearisation point b̂ (mm²/s², i.e. 1 µm/s): only keeps the tangent's
#: 1/b̂ finite at nodes the LP put at zero speed; it binds nowhere a speed matters.
B_GUARD_MM2_S2 = 1e-6

Evaluate = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


# --------------------------------------------------------------------------------------
# Input: limits and the path as the reference sees it
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceLimits:
    """The machine limits the reference obeys (mm/s, mm/s², mm/s³; per axis X, Y, Z)."""

    v_axis_mm_s: np.ndarray
    a_axis_mm_s2: np.ndarray
    j_axis_mm_s3: np.ndarray
    j_path_mm_s3: float
    feed_override: float
    rapid_mm_s: float

    @classmethod
    def from_machine(cls, machine: MachineModel) -> ReferenceLimits:
        axes = list(machine.axes)
        ctl = machine.controller
        return cls(np.array([a.max_velocity_mm_s for a in axes], float),
                   np.array([a.max_accel_mm_s2 for a in axes], float),
                   np.array([a.max_jerk_mm_s3 for a in axes], float),
                   float(ctl.max_path_jerk_mm_s3), float(ctl.feed_override), float(ctl.rapid_feed_mm_s))

    @property
    def smallest_jerk_mm_s3(self) -> float:
        return float(min(self.j_path_mm_s3, self.j_axis_mm_s3.min()))


@dataclass(frozen=True)
class ReferencePath:
    """The path as the reference sees it.

    ``evaluate(s)`` -> (pos (N, 3) mm, T (N, 3), K (N, 3) 1/mm) at any s in [0, L];
    ``feed_at(s)`` -> path-speed cap (N,) mm/s (feed × override, rapid rate on G0) of the block
    owning s; ``rest_s_mm``: where v = 0 (both ends included); ``break_s_mm``: further s that
    must be grid nodes (element boundaries: the feed may change there); ``jump_s_mm``: tangent
    joints where the curvature jumps (line → arc or spline), among the breaks.
    """

    length_mm: float
    evaluate: Evaluate
    feed_at: Callable[[np.ndarray], np.ndarray]
    rest_s_mm: np.ndarray
    break_s_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    jump_s_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def from_path(cls, path: Path, limits: ReferenceLimits) -> ReferencePath:
        """From a :class:`controller.path.Path`: rests at every non-tangent joint, exact stop,
        G0/G1 change, dwell or stop event, and the ends."""
        jt = path.joint_table
        stop_joint = (~jt.tangent_continuous) | jt.exact_stop | jt.motion_change | jt.has_event
        events = [e.s_mm for e in path.events if e.kind in ("dwell", "stop", "exact_stop")]
        rest = np.unique(np.concatenate([[0.0, path.length_mm], jt.s_mm[stop_joint], events]))

        def feed_at(s):
            feed = path.feed_at(s) * limits.feed_override
            return np.where(path.rapid_at(s), limits.rapid_mm_s, feed)

        k_in, k_out = np.asarray(jt.curvature_in), np.asarray(jt.curvature_out)
        size = np.maximum(np.linalg.norm(k_in, axis=1), np.linalg.norm(k_out, axis=1))
        jump = ~stop_joint & (np.linalg.norm(k_out - k_in, axis=1) > 1e-6 * size)  # not rounding noise
        return cls(path.length_mm, lambda s: path.evaluate(s, 2)[:3], feed_at, rest, np.asarray(jt.s_mm),
                   np.asarray(jt.s_mm)[jump])

    @classmethod
    def from_curve(cls, curve, feed_mm_s: float) -> ReferencePath:
        """From any object with ``length_mm`` and ``evaluate(s) -> (pos, T, K, ...)`` (e.g.
        ``tests.support.analytic_paths.AnalyticPath``), one feed, rest at the ends only."""
        length = float(curve.length_mm)
        return cls(length, lambda s: tuple(curve.evaluate(np.asarray(s, float))[:3]),
                   lambda s: np.full(np.shape(s), float(feed_mm_s)), np.array([0.0, length]))


# --------------------------------------------------------------------------------------
# The grid
# --------------------------------------------------------------------------------------


def _graded_offsets(step_mm: float, jerk_mm_s3: float, interval_s: float) -> np.ndarray:
    """Offsets from a rest node on the jerk-limited start s = J·(n·Δ)³/6 (one interval per Δ),
    while their spacing is below ``step_mm``."""
    n_max = int(math.sqrt(2.0 * step_mm / (jerk_mm_s3 * interval_s ** 3))) + 2  # spacing ≈ J·Δ³·n²/2
    s = jerk_mm_s3 * (np.arange(1, n_max + 1) * interval_s) ** 3 / 6.0
    return s[np.diff(np.concatenate([[0.0], s])) < step_mm]


def initial_grid(rp: ReferencePath, grid_mm: float, jerk_mm_s3: float, interval_s: float) -> np.ndarray:
    """Nodes: every rest and break; between them uniform, at most ``grid_mm`` and at most the
    distance 0.8·F·``interval_s`` at the segment's feed cap F (cruising intervals then stay clear
    of the refinement threshold); near rests graded by :func:`_graded_offsets` up to that step."""
    fixed = np.unique(np.concatenate([rp.rest_s_mm, rp.break_s_mm, [0.0, rp.length_mm]]))
    fixed = fixed[(fixed >= 0.0) & (fixed <= rp.length_mm)]
    rest = set(np.round(rp.rest_s_mm, 9).tolist())
    nodes = [fixed[:1]]
    for a, b in zip(fixed[:-1], fixed[1:]):
        if b - a <= 1e-9:
            continue
        step = min(grid_mm, 0.8 * float(rp.feed_at(np.array([0.5 * (a + b)]))[0]) * interval_s)
        grade = _graded_offsets(step, jerk_mm_s3, interval_s)
        grade = grade[grade < 0.5 * (b - a)]
        lo = a + grade if round(a, 9) in rest else np.zeros(0)
        hi = (b - grade)[::-1] if round(b, 9) in rest else np.zeros(0)
        inner_a = lo[-1] if lo.size else a
        inner_b = hi[0] if hi.size else b
        n = max(1, int(math.ceil((inner_b - inner_a) / step - 1e-9)))
        nodes += [lo, np.linspace(inner_a, inner_b, n + 1), hi, [b]]
    s = np.unique(np.concatenate(nodes))
    return s[np.concatenate([[True], np.diff(s) > 1e-12])]


def grid_for_speed(rp: ReferencePath, s_mm: np.ndarray, v_mm_s: np.ndarray, grid_mm: float, jerk_mm_s3: float,
                   interval_s: float) -> np.ndarray:
    """Nodes spaced h(s) = 0.8·``interval_s``·min(v(s), v_start(d)), at most ``grid_mm``, for a
    known speed profile v (at ``s_mm``, interpolated linearly: too fast near rests, hence
    v_start(d) = (J/2)·(6d/J)^(2/3), the jerk-limited start from the nearest rest at the distance
    d, as in :func:`initial_grid`), and at least the first graded offset J·Δ³/6.  Every rest and
    break stays a node; each piece between them gets a whole number of intervals."""
    fixed = np.unique(np.concatenate([rp.rest_s_mm, rp.break_s_mm, [0.0, rp.length_mm]]))
    rest = np.unique(rp.rest_s_mm)
    pos = np.clip(np.searchsorted(rest, s_mm), 1, rest.size - 1)
    d = np.minimum(np.abs(s_mm - rest[pos - 1]), np.abs(rest[pos] - s_mm))
    v_start = 0.5 * jerk_mm_s3 * (6.0 * d / jerk_mm_s3) ** (2.0 / 3.0)
    h = np.clip(0.8 * interval_s * np.minimum(v_mm_s, v_start), jerk_mm_s3 * interval_s ** 3 / 6.0, grid_mm)
    count = np.concatenate([[0.0], np.cumsum(np.diff(s_mm) * 0.5 * (1.0 / h[:-1] + 1.0 / h[1:]))])  # ∫ds/h
    nodes = [fixed[:1]]
    for a, b in zip(fixed[:-1], fixed[1:]):
        if b - a <= 1e-9:
            continue
        ca, cb = np.interp([a, b], s_mm, count)
        n = max(1, int(math.ceil(cb - ca - 1e-9)))
        nodes.append(np.interp(np.linspace(ca, cb, n + 1)[1:], count, s_mm))
    s = np.unique(np.concatenate(nodes))
    return s[np.concatenate([[True], np.diff(s) > 1e-12])]


@dataclass(frozen=True)
class _Grid:
    """Geometry and bounds on one grid (N + 1 nodes, N intervals)."""

    s: np.ndarray  # (N+1,) nodes, mm
    h: np.ndarray  # (N,) interval lengths, mm
    t_mid: np.ndarray  # (N, 3) tangent at the midpoints
    k_mid: np.ndarray  # (N, 3) curvature vector at the midpoints, 1/mm
    ub: np.ndarray  # (N+1,) upper bound of b, mm²/s² (0 at rest nodes)
    rest: np.ndarray  # (N+1,) bool
    jump_dt_s: np.ndarray  # (N+1,) least Δt of the node's jerk row, s: the check period at curvature jumps, else 0

    @classmethod
    def build(cls, rp: ReferencePath, s: np.ndarray, limits: ReferenceLimits, period_s: float) -> _Grid:
        h = np.diff(s)
        mid = s[:-1] + 0.5 * h
        _, t_mid, k_mid = rp.evaluate(mid)
        _, t_node, _ = rp.evaluate(s)
        feed_mid = rp.feed_at(mid)
        with np.errstate(divide="ignore"):
            v2_mid = np.min(limits.v_axis_mm_s ** 2 / t_mid ** 2, axis=1)
            v2_node = np.min(limits.v_axis_mm_s ** 2 / t_node ** 2, axis=1)
        cap_mid = np.minimum(feed_mid ** 2, v2_mid)
        ub = np.minimum(v2_node, np.minimum(np.append(cap_mid, np.inf), np.insert(cap_mid, 0, np.inf)))
        rest = np.zeros(s.size, bool)
        idx = np.searchsorted(s, rp.rest_s_mm)
        idx = np.clip(idx, 0, s.size - 1)
        rest[idx] = True
        ub[rest] = 0.0
        jump_dt = np.zeros(s.size)
        if rp.jump_s_mm.size:
            jump_dt[np.clip(np.searchsorted(s, rp.jump_s_mm), 0, s.size - 1)] = period_s
        return cls(s, h, t_mid, k_mid, ub, rest, jump_dt)


# --------------------------------------------------------------------------------------
# The linear programs
# --------------------------------------------------------------------------------------


def _rows(row, col, val, n_rows, n_cols):
    return sp.csr_matrix((np.concatenate(val), (np.concatenate(row), np.concatenate(col))), shape=(n_rows, n_cols))


def _accel_matrix(g: _Grid, limits: ReferenceLimits):
    """A (3N, N+1): the axis accelerations A_ik / a_i on every interval, axis-major."""
    n_int = g.h.size
    k = np.arange(n_int)
    rows, cols, vals = [], [], []
    for i in range(3):
        lo = (-g.t_mid[:, i] / (2.0 * g.h) + 0.5 * g.k_mid[:, i]) / limits.a_axis_mm_s2[i]
        hi = (g.t_mid[:, i] / (2.0 * g.h) + 0.5 * g.k_mid[:, i]) / limits.a_axis_mm_s2[i]
        rows += [i * n_int + k, i * n_int + k]
        cols += [k, k + 1]
        vals += [lo, hi]
    return _rows(rows, cols, vals, 3 * n_int, n_int + 1)


def _accel_unscaled(g: _Grid) -> list:
    """Per axis (lo, hi) coefficients of A_ik on b_k and b_k+1 (mm/s² per mm²/s²)."""
    out = []
    for i in range(3):
        out.append((-g.t_mid[:, i] / (2.0 * g.h) + 0.5 * g.k_mid[:, i],
                    g.t_mid[:, i] / (2.0 * g.h) + 0.5 * g.k_mid[:, i]))
    return out


def _half_time(h, b_node, b_mid):
    """Time over half an interval of length ``h`` (b linear from ``b_node`` at the node to ``b_mid``
    at the midpoint), h/(√b_node + √b_mid), and its derivatives by b_node and b_mid."""
    rn, rm = np.sqrt(b_node), np.sqrt(b_mid)
    t = h / (rn + rm)
    common = -t / (rn + rm)
    with np.errstate(divide="ignore", invalid="ignore"):
        d_node = np.where(rn > 0.0, common / (2.0 * rn), 0.0)
    return t, d_node, common / (2.0 * rm)


def _jump_pairs(g: _Grid, bh: np.ndarray, reach_s: float):
    """Pairs of interval midpoints (p < k ≤ q) around each curvature-jump node k, as far as
    ``reach_s`` from k on either side (never across a rest): yields (p, q, cols, Δt, ∇Δt) with
    cols the nodes p … q+1, Δt the exact time from m_p to m_q and ∇Δt its gradient on cols."""
    n = g.s.size
    bmid = 0.5 * (bh[:-1] + bh[1:])
    half_in = _half_time(g.h, bh[1:], bmid)  # m_i → s_i+1: (t, d/db_i+1, d/dbmid_i)
    half_out = _half_time(g.h, bh[:-1], bmid)  # s_i → m_i: (t, d/db_i, d/dbmid_i)
    for k in np.flatnonzero(g.jump_dt_s > 0.0):
        if g.rest[k] or k == 0 or k == n - 1:
            continue
        lefts, time_left = [], 0.0
        for p in range(k - 1, max(k - 65, -1), -1):  # interval p, m_p → s_k (at most 64)
            time_left += half_in[0][p] + (half_out[0][p + 1] + half_in[0][p + 1] if p < k - 1 else 0.0)
            lefts.append(p)
            if time_left >= reach_s or g.rest[p]:
                break
        rights, time_right = [], 0.0
        for q in range(k, min(k + 64, n - 1)):  # interval q, s_k → m_q (at most 64)
            time_right += half_out[0][q] + (half_in[0][q - 1] + half_out[0][q - 1] if q > k else 0.0)
            rights.append(q)
            if time_right >= reach_s or g.rest[q + 1]:
                break
        for p in lefts:
            for q in rights:
                cols = np.arange(p, q + 2)
                grad = np.zeros(cols.size)
                dt = 0.0
                pieces = [(p, "in")] + [(i, side) for i in range(p + 1, q) for side in ("out", "in")] + [(q, "out")]
                for i, side in pieces:  # half of interval i: "out" s_i → m_i, "in" m_i → s_i+1
                    tt, d_node, d_mid = (half_out if side == "out" else half_in)
                    dt += tt[i]
                    node = i if side == "out" else i + 1
                    grad[node - p] += d_node[i]
                    grad[i - p] += 0.5 * d_mid[i]
                    grad[i + 1 - p] += 0.5 * d_mid[i]
                yield p, q, cols, dt, grad


def _jerk_rows(g: _Grid, limits: ReferenceLimits, b_hat: np.ndarray):
    """Rows (M, N+1) and rhs (M,) of the linearised jerk constraints at the iterate ``b_hat``.

    The accelerations X (each axis' A_i, and the path acceleration u) live on the intervals, at
    their midpoints; the jerk row of node k is |X_k − X_k−1| ≤ j·Δt_k(b) with Δt_k the exact time
    between the two midpoints (b linear on each interval): a convex function of b_k−1, b_k,
    b_k+1.  Its tangent at b̂ lies below it, so the rows
    ±(X_k − X_k−1) − j·∇Δt̂·b ≤ j·(Δt̂ − ∇Δt̂·b̂), scaled by 1/(j·Δt̂), are met by b only if the
    exact constraint is.  At a rest node the acceleration is zero (a jerk-limited stop) and the
    row bounds the adjacent interval's acceleration over the time from the rest to its midpoint.
    """
    n = g.s.size
    bh = np.where(g.rest, 0.0, np.maximum(b_hat, B_GUARD_MM2_S2))
    bmid = 0.5 * (bh[:-1] + bh[1:])
    coef = _accel_unscaled(g)
    coef.append((-1.0 / (2.0 * g.h), 1.0 / (2.0 * g.h)))  # u_k = (b_k+1 − b_k)/(2 h_k)
    lim = list(limits.j_axis_mm_s3) + [limits.j_path_mm_s3]
    rows, cols, vals, rhs = [], [], [], []
    r0 = 0

    def add(cols_k, vals_k, rhs_k):
        nonlocal r0
        m = rhs_k.size
        r = r0 + np.arange(m)
        for c, v in zip(cols_k, vals_k):
            rows.append(r)
            cols.append(c)
            vals.append(v)
        rhs.append(rhs_k)
        r0 += m

    # interior nodes that are neither rests nor curvature jumps: D = X_k − X_k−1 over
    # Δt = t(m_k−1 → s_k) + t(s_k → m_k)
    node = np.arange(1, n - 1)
    node = node[~g.rest[node]]
    left, right = node - 1, node  # the intervals before and after the node
    t1, d1_node, d1_mid = _half_time(g.h[left], bh[node], bmid[left])
    t2, d2_node, d2_mid = _half_time(g.h[right], bh[node], bmid[right])
    dt = t1 + t2
    grad = (0.5 * d1_mid, d1_node + 0.5 * d1_mid + d2_node + 0.5 * d2_mid, 0.5 * d2_mid)  # on k−1, k, k+1
    lin = (grad[0] * bh[node - 1] + grad[1] * bh[node] + grad[2] * bh[node + 1]) / dt
    smooth = g.jump_dt_s[node] == 0.0  # the axis accelerations step at curvature jumps (rows below)
    for i, ((lo, hi), jl) in enumerate(zip(coef, lim)):
        m = smooth if i < 3 else np.ones(node.size, bool)  # the path acceleration never steps
        d = (-lo[left], lo[right] - hi[left], hi[right])  # X_k − X_k−1 on b_k−1, b_k, b_k+1
        for sign in (1.0, -1.0):
            add((node[m] - 1, node[m], node[m] + 1),
                [(sign * d[c] / (jl * dt) - grad[c] / dt)[m] for c in range(3)], (1.0 - lin)[m])
    # rest nodes: zero acceleration at the rest, the adjacent interval's X reached at its midpoint
    rest_all = np.flatnonzero(g.rest)
    for side in (1, -1):
        rest = rest_all[(rest_all + side >= 0) & (rest_all + side < n)]
        rest = rest[~g.rest[rest + side]]
        other = rest + side
        interval = np.minimum(rest, other)
        t_r, _, d_mid = _half_time(g.h[interval], np.zeros(rest.size), bmid[interval])
        grad = 0.5 * d_mid  # b_mid = b_other / 2
        lin = grad * bh[other] / t_r
        for (lo, hi), jl in zip(coef, lim):
            x = (hi if side == 1 else lo)[interval]
            for sign in (1.0, -1.0):
                add((other,), [sign * x / (jl * t_r) - grad / t_r], 1.0 - lin)
    # curvature jumps: the acceleration steps there (infinite jerk in the continuum); the rows
    # bound its change between any two midpoints around the jump by j·max(Δt, τ), τ the check
    # period (finite differences over τ see a step δ as a jerk of at most 0.75·δ/τ)
    period = float(g.jump_dt_s.max()) if g.jump_dt_s.size else 0.0
    for p, q, pc, dt_pq, grad_pq in _jump_pairs(g, bh, 3.0 * period):
        if dt_pq < period:
            dt_pq, grad_pq = period, np.zeros_like(grad_pq)
        lin_pq = float(grad_pq @ bh[pc]) / dt_pq
        for (lo, hi), jl in zip(coef[:3], lim[:3]):
            d = np.zeros(pc.size)
            d[0] -= lo[p]
            d[1] -= hi[p]
            d[q - p] += lo[q]
            d[q + 1 - p] += hi[q]
            for sign in (1.0, -1.0):
                add(tuple(np.array([c]) for c in pc), [np.array([sign * d[c] / (jl * dt_pq) - grad_pq[c] / dt_pq])
                                                       for c in range(pc.size)], np.array([1.0 - lin_pq]))
    matrix = _rows(rows, cols, vals, r0, n)
    return matrix, np.concatenate(rhs)


def worst_ratio(g: _Grid, limits: ReferenceLimits, b: np.ndarray) -> tuple[float, float]:
    """(largest acceleration-row ratio, largest exact jerk-row ratio) of ``b`` on the grid:
    |A_i|/a_i over the intervals, and |X_k − X_k−1|/(j·Δt_k(b)) (Δt exact, not linearised) over
    the jerk and rest rows.  Scaling b by λ scales the first by λ and the second by λ^1.5 (the
    curvature-jump rows, whose Δt has a floor, scale like λ: they enter as ratio^1.5)."""
    n = g.s.size
    bh = np.where(g.rest, 0.0, np.maximum(b, 0.0))
    bmid = 0.5 * (bh[:-1] + bh[1:])
    coef = _accel_unscaled(g)
    acc = max(float(np.max(np.abs(lo * bh[:-1] + hi * bh[1:]) / a)) for (lo, hi), a in zip(coef, limits.a_axis_mm_s2))
    coef.append((-1.0 / (2.0 * g.h), 1.0 / (2.0 * g.h)))
    lim = list(limits.j_axis_mm_s3) + [limits.j_path_mm_s3]
    node = np.arange(1, n - 1)
    node = node[~g.rest[node]]
    period = float(g.jump_dt_s.max()) if g.jump_dt_s.size else 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = (_half_time(g.h[node - 1], bh[node], bmid[node - 1])[0] + _half_time(g.h[node], bh[node], bmid[node])[0])
        pairs = [(p, q, max(dt_pq, period)) for p, q, _, dt_pq, _ in _jump_pairs(g, bh, 3.0 * period)]
        smooth = g.jump_dt_s[node] == 0.0
        worst = 0.0
        for i, ((lo, hi), jl) in enumerate(zip(coef, lim)):
            x = lo * bh[:-1] + hi * bh[1:]
            m = smooth if i < 3 else np.ones(node.size, bool)
            if m.any():
                worst = max(worst, float(np.nanmax(np.abs(x[node[m]] - x[node[m] - 1]) / (jl * dt[m]))))
            rest_all = np.flatnonzero(g.rest)
            for side in (1, -1):
                rest = rest_all[(rest_all + side >= 0) & (rest_all + side < n)]
                rest = rest[~g.rest[rest + side]]
                interval = np.minimum(rest, rest + side)
                if rest.size:
                    t_r = _half_time(g.h[interval], np.zeros(rest.size), bmid[interval])[0]
                    worst = max(worst, float(np.nanmax(np.abs(x[interval]) / (jl * t_r))))
            for p, q, dt_pq in pairs if i < 3 else ():  # the floor τ: these scale like λ, so ratio^1.5
                worst = max(worst, (abs(x[q] - x[p]) / (jl * dt_pq)) ** 1.5)
    return acc, worst


def feasible_scale(g: _Grid, limits: ReferenceLimits, b: np.ndarray) -> np.ndarray:
    """λ·b with the largest λ ≤ 1 that meets every exact row and bound (b on a new grid, e.g. the
    last solution interpolated after a refinement, need not)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = min(1.0, float(np.nanmin(np.where(b > 0.0, g.ub / b, np.inf))))
    acc, jerk = worst_ratio(g, limits, b)
    lam = min(lam, 1.0 / acc if acc > 0 else 1.0, jerk ** (-2.0 / 3.0) if jerk > 0 else 1.0)
    return np.where(g.rest, 0.0, b) * lam * (1.0 - 1e-9)


@dataclass(frozen=True)
class LpStep:
    """One linear program: its size, its solve time and the cycle time of its solution."""

    rows: int
    cols: int
    nonzeros: int
    solve_s: float
    time_s: float
    grid_nodes: int


def interval_times_s(s_mm: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Duration of each interval (N,), 2·h/(√b_k + √b_k+1): exact for b linear in s, s."""
    root = np.sqrt(np.maximum(b, 0.0))
    with np.errstate(divide="ignore"):
        return 2.0 * np.diff(s_mm) / (root[:-1] + root[1:])


def cycle_time_s(s_mm: np.ndarray, b: np.ndarray) -> float:
    """T = Σ 2·h/(√b_k + √b_k+1), s."""
    return float(np.sum(interval_times_s(s_mm, b)))


def time_gradient(s_mm: np.ndarray, b: np.ndarray) -> np.ndarray:
    """−∂T/∂b_k (N+1,) of :func:`cycle_time_s`, s per mm²/s² (≥ 0; guarded where b = 0)."""
    root = np.sqrt(np.maximum(b, B_GUARD_MM2_S2))
    per = 2.0 * np.diff(s_mm) / (root[:-1] + root[1:]) ** 2  # −∂(interval time)/∂√b
    grad = np.zeros(b.size)
    grad[:-1] += per
    grad[1:] += per
    return grad / (2.0 * root)


def _solve(g: _Grid, a_rows, extra, weight: np.ndarray, method: str, lower=None, upper=None):
    """max Σ weight·b subject to the acceleration rows (both signs), ``extra`` rows and the bounds
    (0 ≤ b ≤ ub, narrowed by ``lower``/``upper`` if given)."""
    n = g.s.size
    blocks, rhs = [a_rows, -a_rows], [np.ones(a_rows.shape[0]), np.ones(a_rows.shape[0])]
    if extra is not None:
        blocks.append(extra[0])
        rhs.append(extra[1])
    matrix = sp.vstack(blocks, format="csr")
    lo = np.zeros(n) if lower is None else np.minimum(lower, g.ub)
    hi = g.ub if upper is None else np.maximum(np.minimum(upper, g.ub), lo)
    bounds = np.column_stack([lo, hi])
    t0 = time.perf_counter()
    res = linprog(-weight / weight.sum(), A_ub=matrix, b_ub=np.concatenate(rhs), bounds=bounds, method=method)
    solve = time.perf_counter() - t0
    if res.status != 0:
        raise RuntimeError(f"reference LP failed: {res.message}")
    b = np.clip(res.x, 0.0, g.ub)
    return b, LpStep(matrix.shape[0], n, matrix.nnz, solve, cycle_time_s(g.s, b), n)


def _line_search(s_mm: np.ndarray, b_old: np.ndarray, b_new: np.ndarray) -> np.ndarray:
    """The point of the segment b_old → b_new with the least cycle time (T is convex in b; every
    point of the segment satisfies the linearised rows, hence the exact ones)."""
    if cycle_time_s(s_mm, b_new) <= cycle_time_s(s_mm, b_old):
        return b_new
    lo, hi = 0.0, 1.0
    for _ in range(40):  # golden section on a convex function of one variable
        m1, m2 = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
        if cycle_time_s(s_mm, b_old + m1 * (b_new - b_old)) <= cycle_time_s(s_mm, b_old + m2 * (b_new - b_old)):
            hi = m2
        else:
            lo = m1
    return b_old + 0.5 * (lo + hi) * (b_new - b_old)


# --------------------------------------------------------------------------------------
# Result and self-check
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceResult:
    """The reference traversal.

    ``time_s``: its cycle time T = Σ 2·h/(√b_k + √b_k+1); ``s_mm``/``b_mm2_s2``: the final grid
    and v² on it (b linear between nodes: constant path acceleration on each interval, the
    trajectory :meth:`s_at` samples); ``steps``: every LP solved (size, solve time, cycle time),
    in order; ``iterations``: LP steps after the first (acceleration-only) one, over all rounds;
    ``refinements``: grid refinement rounds; ``converged``: the last round met ``rtol``;
    ``check``: :func:`self_check` ratios.
    """

    time_s: float
    s_mm: np.ndarray
    b_mm2_s2: np.ndarray
    steps: tuple[LpStep, ...]
    iterations: int
    converged: bool
    refinements: int
    check: dict
    path: ReferencePath = field(repr=False)
    limits: ReferenceLimits = field(repr=False)

    @property
    def speed_mm_s(self) -> np.ndarray:
        """v at the grid nodes (N+1,), mm/s."""
        return np.sqrt(self.b_mm2_s2)

    @property
    def node_time_s(self) -> np.ndarray:
        """Time at each grid node (N+1,), s."""
        return np.concatenate([[0.0], np.cumsum(interval_times_s(self.s_mm, self.b_mm2_s2))])

    def s_at(self, t_s: np.ndarray) -> np.ndarray:
        """Arc length at times ``t_s`` (constant path acceleration on each interval), mm."""
        s_n, b_n = self.s_mm, self.b_mm2_s2
        t_node = self.node_time_s
        t = np.clip(np.asarray(t_s, float), 0.0, t_node[-1])
        k = np.clip(np.searchsorted(t_node, t, side="right") - 1, 0, s_n.size - 2)
        b0, b1 = b_n[k], b_n[k + 1]
        dt = t - t_node[k]
        s = s_n[k] + np.sqrt(b0) * dt + (b1 - b0) / (4.0 * (s_n[k + 1] - s_n[k])) * dt * dt
        return np.minimum(s, s_n[k + 1])


def self_check(result: ReferenceResult, period_s: float = 0.001) -> dict:
    """Largest ratio to each limit of the reference sampled every ``period_s``.

    s(t) from :meth:`ReferenceResult.s_at`, positions r(s(t)), then backward differences over
    the period (the machine at rest before t = 0 and after the end), as the IPO checks do.
    Keys: ``velocity``, ``acceleration``, ``jerk`` (largest over axes), ``path_jerk`` (s⃛ vs
    MD20600), ``feed`` (ṡ vs the feed cap), and ``jerk_s_mm`` (where the largest axis jerk is).
    """
    lim = result.limits
    n = int(math.ceil(result.time_s / period_s)) + 1
    t = np.arange(-3, n + 3) * period_s
    s = result.s_at(t)
    pos = result.path.evaluate(s)[0]
    vel = np.diff(pos, axis=0) / period_s
    acc = np.diff(pos, 2, axis=0) / period_s ** 2
    jerk = np.diff(pos, 3, axis=0) / period_s ** 3
    sdot = np.diff(s) / period_s
    s3 = np.diff(s, 3) / period_s ** 3
    feed = result.path.feed_at(np.minimum(s[1:], result.path.length_mm))
    j_ratio = np.max(np.abs(jerk) / lim.j_axis_mm_s3, axis=1)
    return {
        "velocity": float(np.max(np.abs(vel) / lim.v_axis_mm_s)),
        "acceleration": float(np.max(np.abs(acc) / lim.a_axis_mm_s2)),
        "jerk": float(j_ratio.max()),
        "path_jerk": float(np.max(np.abs(s3)) / lim.j_path_mm_s3),
        "feed": float(np.max(sdot / feed)),
        "jerk_s_mm": float(s[int(np.argmax(j_ratio)) + 3]),
        "period_s": period_s,
    }


# --------------------------------------------------------------------------------------
# The driver
# --------------------------------------------------------------------------------------


def _refine(s: np.ndarray, b: np.ndarray, max_interval_s: float) -> np.ndarray | None:
    """Split every interval that takes longer than ``max_interval_s`` into equal parts that each
    take about that long at the current speeds (at most 64 per round); None if none does, or if
    the grid would grow more than fourfold (a solution far from converged: the check shows it)."""
    dt = interval_times_s(s, b)
    parts = np.where(np.isfinite(dt), np.ceil(dt / max_interval_s - 1e-9), 64.0)
    parts = np.clip(parts, 1, 64).astype(int)
    if parts.max() <= 1 or parts.sum() > 4 * parts.size:  # none too slow, or a runaway: stop
        return None
    h = np.diff(s)
    pieces = [s[:-1][parts == 1], s[-1:]]
    for p in np.unique(parts[parts > 1]):
        k = np.flatnonzero(parts == p)
        pieces.append((s[k][:, None] + h[k][:, None] * (np.arange(p) / p)).ravel())
    return np.unique(np.concatenate(pieces))


def reference(path_or_curve, machine: MachineModel | str = "kx10", grid_mm: float = 0.05, *,
              overrides=(), feed_mm_s: float | None = None, period_s: float = 0.001,
              max_interval_s: float | None = None, rtol: float = 1e-4, max_iterations: int = 40, max_refinements: int = 12,
              method: str = "highs", objective: str = "time", progress: Callable[[str], None] | None = None) -> ReferenceResult:
    """The jerk-limited time-optimal traversal of a path (see the module docstring).

    Parameters
    ----------
    path_or_curve : controller.path.Path, ReferencePath, or a curve with ``length_mm`` and
        ``evaluate(s)`` (then ``feed_mm_s`` is required; rest at the ends only)
    machine : MachineModel or name; ``overrides`` like ``"controller.max_path_jerk_mm_s3=50000"``
    grid_mm : nominal node spacing, mm
    period_s : the check period τ of :func:`self_check`, s
    max_interval_s : longest time one grid interval may take (default τ/4), s: the grid is
        graded near rests and refined until every interval is that short, so the τ finite
        differences average several of the LP's constant-acceleration steps (measured on the
        sine path: intervals up to τ/2 give path-jerk ratios up to 1.005, τ/4 1.0003; the
        time moves by 2e-6).  The LP steps run first on a grid of intervals up to four times that
        (at most ``grid_mm`` long), then on this one.
    rtol : relative change of the cycle time between two LP steps that ends a round
    method : scipy ``linprog`` method ("highs", "highs-ds", "highs-ipm")

    Returns
    -------
    ReferenceResult
    """
    say = progress or (lambda text: None)
    mach = machine if isinstance(machine, MachineModel) else load_machine(machine, overrides)
    if isinstance(machine, MachineModel) and overrides:
        mach = machine.with_overrides(overrides)
    limits = ReferenceLimits.from_machine(mach)
    if isinstance(path_or_curve, ReferencePath):
        rp = path_or_curve
    elif isinstance(path_or_curve, Path):
        rp = ReferencePath.from_path(path_or_curve, limits)
    else:
        if feed_mm_s is None:
            raise ValueError("a curve needs feed_mm_s")
        rp = ReferencePath.from_curve(path_or_curve, feed_mm_s)

    interval_s = 0.25 * period_s if max_interval_s is None else max_interval_s
    levels = (4.0 * interval_s, interval_s)  # coarse to fine: most LP steps run on the coarse grid
    steps: list[LpStep] = []

    def iterate(g: _Grid, b_hat: np.ndarray) -> tuple[np.ndarray, bool]:
        """Trust-region LP steps on one grid from a feasible ``b_hat`` until the cycle time settles.

        Each LP minimises the cycle time linearised at b̂ with each speed kept within a factor
        (1 + δ) of b̂'s; a step that lowers T is taken (δ doubles when the linear model predicted
        the decrease well, halves when it did not), one that does not is refused (δ halves)."""
        a_rows = _accel_matrix(g, limits)
        t_hat = cycle_time_s(g.s, b_hat)
        delta = 0.5
        for _ in range(max_iterations):
            grad = time_gradient(g.s, b_hat)
            span = (1.0 + delta) ** 2
            b_lp, step = _solve(g, a_rows, _jerk_rows(g, limits, b_hat), grad, method,
                                lower=b_hat / span, upper=b_hat * span)
            steps.append(step)
            t_lp = cycle_time_s(g.s, b_lp)
            predicted = float(grad @ (b_lp - b_hat))
            gain = t_hat - t_lp
            say(f"LP step {len(steps) - 1}: T = {min(t_lp, t_hat):.6f} s (δ = {delta:.3g}; {step.rows} rows, "
                f"{g.s.size} nodes, {step.solve_s:.2f} s)")
            if gain > 0.0:
                b_hat, t_hat = b_lp, t_lp
                delta = min(2.0 * delta, 4.0) if gain > 0.75 * predicted else (0.5 * delta if gain < 0.25 * predicted else delta)
                if gain <= rtol * t_hat:
                    return b_hat, True
            else:
                delta *= 0.5
                if predicted <= rtol * t_hat:
                    return b_hat, True
        return b_hat, False

    g, b_hat, converged, refinements = None, None, False, 0
    for level in levels:
        if g is None:  # graded near rests, uniform at most 0.8·F·level elsewhere
            s = initial_grid(rp, grid_mm, limits.smallest_jerk_mm_s3, level)
        else:  # spaced for the last solution's speed
            s = grid_for_speed(rp, g.s, np.sqrt(b_hat), grid_mm, limits.smallest_jerk_mm_s3, level)
            b_hat = np.interp(s, g.s, b_hat)
            say(f"grid for intervals <= {level * 1e3:.3g} ms: {s.size} nodes")
        g = _Grid.build(rp, s, limits, period_s)
        if b_hat is not None:
            b_hat = feasible_scale(g, limits, b_hat)
        if b_hat is None:  # first iterate: velocity and acceleration only, max ∫v² ds
            weight = np.zeros(g.s.size)
            weight[:-1] += 0.5 * g.h
            weight[1:] += 0.5 * g.h
            b_hat, step = _solve(g, _accel_matrix(g, limits), None, weight, method)
            steps.append(step)
            say(f"acceleration-only LP: {step.time_s:.4f} s ({step.rows} rows, {step.solve_s:.2f} s)")
            # one LP with the jerk rows linearised there, no trust region: feasible
            b_hat, step = _solve(g, _accel_matrix(g, limits), _jerk_rows(g, limits, b_hat),
                                 time_gradient(g.s, b_hat), method)
            steps.append(step)
            say(f"first jerk LP: {step.time_s:.4f} s ({step.rows} rows, {step.solve_s:.2f} s)")
        b_hat, converged = iterate(g, b_hat)
        while refinements < max_refinements:  # the solution moved: split what got too slow
            finer = _refine(g.s, b_hat, level)
            if finer is None:
                break
            refinements += 1
            b_hat = np.interp(finer, g.s, b_hat)
            g = _Grid.build(rp, finer, limits, period_s)
            b_hat = feasible_scale(g, limits, b_hat)
            say(f"refinement {refinements} (intervals <= {level * 1e3:.3g} ms): {finer.size} nodes")
            b_hat, converged = iterate(g, b_hat)
    iterations = len(steps) - 1
    result = ReferenceResult(cycle_time_s(g.s, b_hat), g.s, b_hat, tuple(steps), iterations, converged,
                             refinements, {}, rp, limits)
    object.__setattr__(result, "check", self_check(result, period_s))
    return result
