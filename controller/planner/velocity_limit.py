"""Velocity-limit curve: PathSamples + PlannerLimits -> VelocityLimit (v_lim(s), why it binds,
and the 1-D path limits A(s) for |s̈| and J(s) for |s⃛|).

Axis kinematics along r(s) with T, K, Q the first three s-derivatives of r:

    v_i = v·T_i,   a_i = s̈·T_i + v²·K_i,   j_i = s⃛·T_i + 3·v·s̈·K_i + v³·Q_i.

How the axis limits a_i, j_i are shared between the path terms (s̈·T_i, s⃛·T_i) and the
curvature terms (v²·K_i; 3·v·s̈·K_i + v³·Q_i) is ``PlannerLimits.accel_split``:

* "exact": v_lim holds the caps at which a constant speed is possible on every axis
  (v²·|K_i| <= a_i, v³·|Q_i| <= j_i), and A, J are the whole axis limits along the tangent
  (min_i a_i/|T_i|, min(MAX_PATH_JERK, min_i j_i/|T_i|)).  Where speed and path acceleration
  together exceed an axis limit, the planner finds it on its own plan and lowers v_lim, A
  and J there (``axis_check.py``): nothing is reserved in advance.
* "md20602": on curved samples (K != 0: arcs, splines, blends) the curvature terms get the
  shares c·a_i and c_j·j_i, the path terms the rest (A = (1 - c)·min_i a_i/|T_i|,
  J = (1 - c_j)·min_i j_i/|T_i|), so the caps are v²·|K_i| <= c·a_i and
  3·v·A·|K_i| + v³·|Q_i| <= c_j·j_i (a cubic in v, closed form).  Straight samples keep the
  whole limits.  c = 0 (c_j = 0): no reservation, each part alone may use the whole limit.

The other caps: the programmed feed (a block-boundary sample takes the lower feed of its two
blocks), axis velocity v <= vmax_i/|T_i|, the IPO chord error v <= sqrt(8·tol/|K|)/T_ipo, the
knee rule at non-tangent joints v·|T_out,i - T_in,i| <= f·a_i·T_ipo (MD32310), in SOFT the
knee jerk (the velocity jump v·|ΔT_i| and the centripetal step v²·|ΔK_i| of a knee within
J_trans,i in the set-points' third differences, ``knee_jerk_cap``) and the transition jerk at curvature jumps
v²·|K_out,i - K_in,i| <= J_trans,i·T_ipo (MD32432), zero at stops and at both ends, and the
look-ahead cap (``lookahead.py``).  An arc (G2/G3) runs at one speed: its caps are replaced by
their minimum over the arc.

Smooth caps are eroded by one sample (min over i-1, i, i+1) so that enforcing them at the
samples also covers the path between samples, as long as no cap dips below both neighbours
between two samples: ``grid.refine_grid`` makes the grid dense enough for that.

Knee jerk (why T_ipo²): a velocity jump Δv of one axis at a time t_k between two set-points
t_m-1 < t_k <= t_m adds the hinge Δv·max(t - t_k, 0) to the set-points.  With φ = (t_m - t_k)/T
its backward third differences are Δv·T·(φ, 1 - 2φ, φ - 1) at m, m+1, m+2 (zero elsewhere), so
the finite-difference jerk of the jump is at most Δv/T² (φ -> 0), and its second difference
(acceleration) at most Δv/T, the MD32310 rule's measure.
"""

from __future__ import annotations

import numpy as np

from controller.errors import PlanningError
from controller.planner.budget import AxisGeometry, max3, min3, which3
from controller.planner.lookahead import lookahead_cap
from controller.planner.types import (
    LimitReason,
    PathSamples,
    PlannerInternalError,
    PlannerLimits,
    Profile,
    VelocityLimit,
)


def _inverse_max(ratio: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """1 / max_i ratio_i and its axis, for (3, N) ratios like |T_i|/vmax_i."""
    top = max3(ratio)
    with np.errstate(divide="ignore", over="ignore"):
        return 1.0 / top, which3(ratio, top)


def centripetal_jerk_cap(k_abs: np.ndarray, q_abs: np.ndarray, a_path: np.ndarray, j_share: np.ndarray):
    """Largest v with |Q_i|·v³ + 3·a_path·|K_i|·v <= j_share_i, per axis ((3, N) arrays, mm/s).

    The depressed cubic x³ + p·x = q (p = 3·a_path·|K_i|/|Q_i|, q = j_share_i/|Q_i|) by the
    stable Cardano form; |Q_i| = 0 leaves the linear cap j_share_i/(3·a_path·|K_i|).
    """
    j = np.broadcast_to(np.asarray(j_share, dtype=float), k_abs.shape)
    lin = 3.0 * a_path * k_abs
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        v_lin = np.where(lin > 0.0, j / lin, np.inf)
        p = lin / q_abs
        q = j / q_abs
        sqrt_delta = np.sqrt(0.25 * q * q + (p / 3.0) ** 3)
        u = np.cbrt(0.5 * q + sqrt_delta)
        w = p / (3.0 * u)
        v_both = q / (u * u + u * w + w * w)
        v_cube = np.cbrt(q)
        v = np.where(q_abs > 0.0, np.where(np.isfinite(v_both) & (v_both > 0.0), v_both, np.minimum(v_cube, v_lin)),
                     v_lin)
    return np.minimum(v, v_lin)


def path_limits(geo: AxisGeometry, limits: PlannerLimits) -> tuple[np.ndarray, np.ndarray]:
    """Path limits A (N,) mm/s² and J (N,) mm/s³ before erosion: the tangent's whole axis
    limits, times the path share on curved samples with accel_split = "md20602"."""
    _, a_share, _, j_share = limits.shares()
    with np.errstate(divide="ignore"):
        a_tan = 1.0 / max3(geo.t_abs / geo.a_max_mm_s2)
        j_tan = 1.0 / max3(geo.t_abs / geo.j_max_mm_s3)
    a = np.where(geo.curved, a_share * a_tan, a_tan)
    j = np.minimum(float(limits.max_path_jerk_mm_s3), np.where(geo.curved, j_share * j_tan, j_tan))
    return a, j


def _smooth_caps(limits: PlannerLimits, geo: AxisGeometry, a_path: np.ndarray, with_jerk: bool):
    """The caps that vary smoothly along the path: list of (v (N,), reason, axis (N,))."""
    c_a, _, c_j, _ = limits.shares()
    v_axis, ax_v = _inverse_max(geo.t_abs / np.asarray(limits.v_max_mm_s)[:, None])
    n = geo.curved.size
    curved = np.flatnonzero(geo.curved)
    k_c = geo.k_abs[:, curved]
    v_acc2, ax_a = np.full(n, np.inf), np.zeros(n, dtype=np.int8)
    v_acc2[curved], ax_a[curved] = _inverse_max(k_c / (c_a * geo.a_max_mm_s2))
    kappa = np.sqrt(k_c[0] ** 2 + k_c[1] ** 2 + k_c[2] ** 2)
    v_chord = np.full(n, np.inf)
    with np.errstate(divide="ignore"):
        v_chord[curved] = np.sqrt(8.0 * limits.chord_tolerance_mm / kappa) / limits.ipo_cycle_s
    none = np.full(n, -1, dtype=np.int8)
    caps = [
        (v_axis, LimitReason.AXIS_VELOCITY, ax_v),
        (np.sqrt(v_acc2), LimitReason.CENTRIPETAL_ACCEL, ax_a),
        (v_chord, LimitReason.CHORD_ERROR, none),
    ]
    if with_jerk:
        v_jerk, ax_j = np.full(n, np.inf), np.zeros(n, dtype=np.int8)
        # exact: the constant-speed cap v³·|Q_i| <= j_i (the cross term is the axis check's);
        # md20602: the cross term with the whole path acceleration budget A
        a_cross = np.zeros(curved.size) if limits.exact else a_path[curved]
        v_j = centripetal_jerk_cap(k_c, geo.q_abs[:, curved], a_cross, c_j * geo.j_max_mm_s3)
        v_jerk[curved] = min3(v_j)
        ax_j[curved] = which3(v_j, v_jerk[curved])
        caps.append((v_jerk, LimitReason.CENTRIPETAL_JERK, ax_j))
    return caps


def smooth_cap(geo: AxisGeometry, limits: PlannerLimits, with_jerk: bool = True) -> np.ndarray:
    """Lower envelope (N,) of the caps that vary smoothly along the path (axis velocity,
    centripetal acceleration and jerk, chord error), before erosion, in mm/s."""
    a_path, _ = path_limits(geo, limits)
    return _combine(_smooth_caps(limits, geo, a_path, with_jerk))[0]


def _combine(caps) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lower envelope of caps [(v, reason, axis)], with the reason and axis of the winner."""
    v0, r0, a0 = caps[0]
    shape = np.shape(v0)
    best = np.array(np.broadcast_to(v0, shape), dtype=float)
    reason = np.array(np.broadcast_to(np.asarray(r0, dtype=np.int8), shape))
    axis = np.array(np.broadcast_to(a0, shape), dtype=np.int8)
    for v, r, ax in caps[1:]:
        lower = v < best
        np.copyto(best, v, where=lower)
        np.copyto(reason, np.asarray(r, dtype=np.int8), where=lower)
        np.copyto(axis, np.asarray(ax).astype(np.int8), where=lower)
    return best, reason, axis


def _erode(v: np.ndarray, reason: np.ndarray, axis: np.ndarray):
    """Min over each sample and its two neighbours (keeps the reason of the minimum)."""
    out = [v.copy(), reason.copy(), axis.copy()]
    left = v[:-1] < v[1:]  # sample i's left neighbour is lower
    for o, x in zip(out, (v, reason, axis)):
        np.copyto(o[1:], x[:-1], where=left)
    right = v[1:] < out[0][:-1]  # sample i's right neighbour is lower than the choice so far
    for o, x in zip(out, (v, reason, axis)):
        np.copyto(o[:-1], x[1:], where=right)
    return tuple(out)


def _erode_min(x: np.ndarray) -> np.ndarray:
    """min over each sample and its two neighbours."""
    out = x.copy()
    np.minimum(out[1:], x[:-1], out=out[1:])
    np.minimum(out[:-1], x[1:], out=out[:-1])
    return out


def _arcs_at_one_speed(samples: PathSamples, v: np.ndarray, reason: np.ndarray, axis: np.ndarray) -> None:
    """Replace the caps of every arc by their minimum over the arc (in place), so that an arc
    runs at one speed: its axis components of T, K, Q turn around the circle, and a cap that
    follows them would make the feed ripple inside the block."""
    arc = samples.arc_id
    on = np.flatnonzero(arc >= 0)
    if on.size == 0:
        return
    ids = arc[on]
    starts = np.flatnonzero(np.concatenate([[True], ids[1:] != ids[:-1]]))
    low = np.minimum.reduceat(v[on], starts)
    lengths = np.diff(np.append(starts, on.size))
    v_run = np.repeat(low, lengths)
    # the reason and axis of the lowest sample of each arc
    first_low = np.maximum.reduceat(np.where(v[on] == v_run, -np.arange(on.size), -on.size), starts)
    at = -first_low
    reason[on], axis[on] = np.repeat(reason[on][at], lengths), np.repeat(axis[on][at], lengths)
    v[on] = v_run


def feed_cap(samples: PathSamples) -> np.ndarray:
    """Programmed feed cap (N,) in mm/s: a sample on a block boundary takes the lower feed of the
    two blocks.

    Raises
    ------
    PlanningError
        A feed that is not positive and finite (names the NC line).
    """
    feed = samples.feed_mm_s.copy()
    if samples.block_end_s_mm.size > 1:
        ib = samples.block_end_index[:-1]
        nxt = np.minimum(ib + 1, feed.size - 1)
        feed[ib] = np.minimum(samples.feed_mm_s[ib], samples.feed_mm_s[nxt])
    bad = ~(feed > 0.0) | ~np.isfinite(feed)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise PlanningError(
            f"NC line {samples.line[k]}: programmed feed {feed[k]} mm/s at s = {samples.s_mm[k]:.3f} mm"
            " must be positive and finite"
        )
    return feed


def _joint_cap(idx: np.ndarray, ratio: np.ndarray, v: np.ndarray, reason: np.ndarray, axis: np.ndarray,
               code: LimitReason, power: float = 1.0) -> None:
    """Cap v in place at joint samples ``idx`` (J,) to (1/max_i ratio_i)^power ((3, J) ratios)."""
    worst, ax = _inverse_max(ratio)
    v_cap = worst ** power
    np.minimum.at(v, idx, v_cap)  # several joints on one sample: the lowest wins
    hit = v[idx] == v_cap
    reason[idx[hit]] = code
    axis[idx[hit]] = ax[hit]


def knee_jerk_cap(dt_abs: np.ndarray, dk_abs: np.ndarray, jerk_mm_s3: np.ndarray, ipo_cycle_s: float) -> np.ndarray:
    """Largest speed v (same shape, mm/s) at a knee whose set-point jerk stays within
    ``jerk_mm_s3`` on an axis whose tangent jumps by ``dt_abs`` = |ΔT_i| and whose curvature
    jumps by ``dk_abs`` = |ΔK_i| (1/mm) there, with the IPO cycle T.

    At the knee the axis velocity jumps by Δv = v·ΔT_i and the axis acceleration by
    Δa = v²·ΔK_i (the path acceleration is zero at a speed minimum).  Their backward third
    differences (module docstring) are, with φ in (0, 1] the knee's place in its IPO cycle,
    Δv/T²·(φ, 1 − 2φ, φ − 1) and Δa/(2T)·(φ², 1 + 2φ − 2φ², (1 − φ)²).  In u = 1 − 2φ the
    middle one is u·Δv/T² + (3 − u²)/4·Δa/T, and u takes either sign, so the largest jerk is,
    with A = |Δv|/T² and B = |Δa|/T,

        F = A + B/2                 if B <= 2A   (at u = ±1, the knee on a set-point)
        F = A²/B + 3B/4             otherwise    (at u = 2A/B)

    which is also above the other two differences (at most A + B/2).  F grows with v, so
    F(v) = J has one root: the quadratic A + B/2 = J in the first case, else
    A²/B + 3B/4 = J (A²/B = v²·a²/b with a = |ΔT_i|/T², b = |ΔK_i|/T).
    """
    a = np.asarray(dt_abs, dtype=float) / ipo_cycle_s**2
    b = np.asarray(dk_abs, dtype=float) / ipo_cycle_s
    j = np.asarray(jerk_mm_s3, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        v1 = 2.0 * j / (a + np.sqrt(a * a + 2.0 * b * j))  # a·v + b·v²/2 = J, stable root
        v2 = np.sqrt((j - a * a / b) / (0.75 * b))
        v = np.where(b * v1 <= 2.0 * a, v1, v2)
    return np.where((a == 0.0) & (b == 0.0), np.inf, v)


def apply_knee_caps(samples: PathSamples, limits: PlannerLimits, v_mm_s: np.ndarray, reason: np.ndarray,
                    axis: np.ndarray, soft: bool = False) -> None:
    """Apply the knee rules in place at the knee samples.

    MD32310 (every profile): v·|T_out,i − T_in,i| <= f·a_i·T_ipo (reason KNEE).  SOFT with a
    transition jerk J_i (MD32432): also the set-point jerk of the knee's velocity jump
    v·|ΔT_i| together with its centripetal acceleration step v²·|ΔK_i| stays within J_i
    (``knee_jerk_cap``; reason KNEE_JERK), with the jumps of every knee closer than 3·T_ipo·v
    added up (they meet in one third difference).
    """
    if samples.knee_s_mm.size == 0:
        return
    idx = samples.knee_index
    jump = np.abs(samples.knee_dir_out - samples.knee_dir_in).T  # (3, J)
    allowed = limits.max_accel_ovl_factor * np.asarray(limits.a_max_mm_s2) * limits.ipo_cycle_s
    _joint_cap(idx, jump / allowed[:, None], v_mm_s, reason, axis, LimitReason.KNEE)
    if soft and limits.transition_jerk_mm_s3 is not None:
        t_ipo = limits.ipo_cycle_s
        j_trans = np.broadcast_to(np.asarray(limits.transition_jerk_mm_s3, dtype=float)[:, None], jump.shape)
        dk = np.abs(samples.knee_dk).T  # (3, J)
        alone = min3(knee_jerk_cap(jump, dk, j_trans, t_ipo))
        # knees closer than three IPO cycles of travel share one third difference: their jumps
        # add up, so each knee's cap uses the sums of |ΔT_i| and |ΔK_i| of the knees within
        # 3·T_ipo·v of it, v = the lower of its own single-knee cap and the velocity limit at the
        # knee (both upper bounds of the speed there; a bound taken over the whole range, e.g. a
        # G0's rapid rate, would let a longer look-ahead slow every knee down)
        s_k = samples.knee_s_mm
        order = np.argsort(s_k, kind="stable")
        s_sorted = s_k[order]
        width = 3.0 * t_ipo * np.minimum(alone, v_mm_s[idx])
        lo = np.searchsorted(s_sorted, s_k - width, side="left")
        hi = np.searchsorted(s_sorted, s_k + width, side="right")
        sums = []
        for x in (jump, dk):
            cum = np.concatenate([np.zeros((3, 1)), np.cumsum(x[:, order], axis=1)], axis=1)
            sums.append(np.maximum(cum[:, hi] - cum[:, lo], x))
        v_cap = knee_jerk_cap(sums[0], sums[1], j_trans, t_ipo)
        with np.errstate(divide="ignore"):
            _joint_cap(idx, 1.0 / v_cap, v_mm_s, reason, axis, LimitReason.KNEE_JERK)


def _transition_caps(samples: PathSamples, limits: PlannerLimits, v: np.ndarray, reason, axis) -> None:
    """Cap the speed in place at curvature jumps (MD32432): the axis acceleration v²·K_i steps
    by v²·ΔK_i within one IPO cycle, so v²·|ΔK_i| <= J_i·T_ipo with J the transition jerk."""
    if limits.transition_jerk_mm_s3 is None or samples.jump_s_mm.size == 0:
        return
    allowed = np.asarray(limits.transition_jerk_mm_s3) * limits.ipo_cycle_s  # mm/s² per cycle
    ratio = np.abs(samples.jump_dk).T / allowed[:, None]  # 1/v² per axis
    _joint_cap(samples.jump_index, ratio, v, reason, axis, LimitReason.TRANSITION_JERK, power=0.5)


def velocity_limit(
    samples: PathSamples,
    limits: PlannerLimits,
    profile: Profile = Profile.SOFT,
    *,
    lookahead: bool = True,
    geometry: AxisGeometry | None = None,
) -> VelocityLimit:
    """Compute the velocity-limit curve v_lim(s), what binds it, and the path limits A, J.

    Parameters
    ----------
    samples : PathSamples
        The path on its arc-length grid (N samples).
    limits : PlannerLimits
        Machine limits.
    profile : Profile
        SOFT (jerk-limited) or BRISK.  BRISK has no jerk limit, so it skips the jerk caps and
        brakes with acceleration steps in the look-ahead cap.
    lookahead : bool
        Include the look-ahead buffer cap (tagged LOOKAHEAD).
    geometry : AxisGeometry, optional
        ``AxisGeometry.from_samples(samples, limits)`` if already made (it is reused).

    Returns
    -------
    VelocityLimit
        v_lim (N,) in mm/s with reason/axis codes, and the path limits a_path (N,) in mm/s²
        and j_path (N,) in mm/s³ (in the exact mode the planners lower them further where
        their own plan needs it).

    Raises
    ------
    PlanningError
        A programmed feed that is not positive and finite.
    PlannerInternalError
        A velocity limit or a path limit that is not a number (bad samples: a bug upstream).
    """
    geo = AxisGeometry.from_samples(samples, limits) if geometry is None else geometry
    soft = profile is Profile.SOFT
    a_path, j_path = path_limits(geo, limits)
    smooth = _combine(_smooth_caps(limits, geo, a_path, soft))
    _arcs_at_one_speed(samples, *smooth)
    smooth = _erode(*smooth)
    a_path, j_path = _erode_min(a_path), _erode_min(j_path)
    none = np.full(samples.s_mm.size, -1, dtype=np.int8)
    caps = [(feed_cap(samples), LimitReason.FEED, none), smooth]
    if lookahead:
        caps.append((lookahead_cap(samples, a_path, j_path, limits.lookahead_blocks, profile),
                     LimitReason.LOOKAHEAD, none))
    v, reason, axis = _combine(caps)  # arrays of its own (modified in place below)
    apply_knee_caps(samples, limits, v, reason, axis, soft=soft)
    if soft:  # BRISK has no jerk limit
        _transition_caps(samples, limits, v, reason, axis)
    stops = np.concatenate([[0, samples.s_mm.size - 1], samples.stop_index])
    v[stops] = 0.0
    reason[stops] = LimitReason.STOP
    axis[stops] = -1
    _check_traversable(samples, v)
    _check_path_limits(samples, a_path, j_path if soft else None)
    return VelocityLimit(samples.s_mm, v, reason, axis, samples.line, a_path, j_path)


def _check_path_limits(samples: PathSamples, a_path: np.ndarray, j_path: np.ndarray | None) -> None:
    """a_path (and for SOFT j_path) must be positive numbers."""
    for name, x, unit in (("acceleration", a_path, "mm/s²"), ("jerk", j_path, "mm/s³")):
        bad = None if x is None else ~(x > 0.0) | ~np.isfinite(x)
        if bad is not None and np.any(bad):
            k = int(np.argmax(bad))
            raise PlannerInternalError(f"path {name} limit {x[k]:.6g} {unit} is not a positive number",
                                       s_mm=float(samples.s_mm[k]))


def _check_traversable(samples: PathSamples, v: np.ndarray) -> None:
    bad = ~(v >= 0.0)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise PlannerInternalError(f"the velocity limit at s = {samples.s_mm[k]:.4f} mm is not a number "
                                   "(the tangent/curvature samples there are not finite)", s_mm=float(samples.s_mm[k]))
