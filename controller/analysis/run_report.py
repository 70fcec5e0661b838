"""The report of one simulated run: the stages' outputs -> RunReport (``metrics.json``).

Input: the NC program, its path, the planner samples and feed plan, the cycle loop's
:class:`~controller.ipo.loop.CycleRun`, the dwell time and, optionally, the toppra reference
time.  Output: :class:`RunReport`, frozen; ``RunReport.to_dict()`` is ``metrics.json``.

Two kinds of measures:

* over **every** IPO cycle, from the cycle loop: cycle time, time shares below 50/90 % of the
  programmed feed, following error, first-order contour error, limit violations, exemptions
  and limit use;
* on every planner sample, from the plan: the slowest zones and the limit that holds each;
* the **exact** distances (Er, contour and total error, :func:`controller.analysis.measure_run`),
  on the rows the cycle loop kept, at most ``MAX_EXACT_SAMPLES`` of them (every k-th IPO cycle
  and the last one on long runs), against the commanded path sampled every
  :func:`reference_step_mm` (refined on the exact path between samples) and the CAM polyline
  (:func:`cam_points`: the program's own programmed points, unless the caller gives one).

This module reads the types of the stages before it (nc, path, planner, ipo); nothing there
imports it.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import chain
from operator import attrgetter
from typing import Any

import numpy as np

from controller.analysis import Curve, RunArrays, RunMeasures, measure_run
from controller.analysis._arrays import interval_weights
from controller.analysis.categories import time_by_category
from controller.analysis.tables import to_jsonable
from controller.ipo.limits import LimitReport, LimitViolation
from controller.ipo.loop import CycleRun
from controller.nc import Motion, NcProgram
from controller.path import Path
from controller.perf import searchsorted_sorted
from controller.planner import FeedPlan, LimitReason, PathSamples, Profile

#: The exact distances (Er, contour, total) use at most this many IPO samples (evenly strided)
#: on long runs; the cycle loop keeps as many rows (``controller.ipo.loop.KEEP_ROWS``).
MAX_EXACT_SAMPLES = 500_000
#: Path sample step for the exact distance references, mm (finer than any CAM chord; distances
#: are refined on the exact path between samples, so a coarser step costs no accuracy).
REFERENCE_STEP_MM = 0.05
#: At most this many reference samples on long paths (the step grows beyond 0.05 mm).
MAX_REFERENCE_SAMPLES = 400_000
#: Zones of the plan reported in ``slowest_zones``, and the feed ratio below which a zone is slow.
SLOWEST_ZONES, SLOW_FEED_RATIO = 5, 0.9

CamPolyline = tuple[np.ndarray, np.ndarray]


def reference_step_mm(length_mm: float) -> float:
    """Sample step of the exact-distance references for a path of ``length_mm``, mm."""
    return max(REFERENCE_STEP_MM, length_mm / MAX_REFERENCE_SAMPLES)


def cam_points(program: NcProgram, path: Path, *, with_s: bool = False) -> CamPolyline:
    """The CAM reference polyline of a program: its programmed points, (K, 3) mm and NC lines (K,)
    (and with ``with_s`` their s on the controller path (K,) mm: 0 for the start point, the end
    of its block for an end point, the point's own s for an arc point — the measures' homes).

    Line and spline blocks contribute their end point (spline points are the programmed
    points, i.e. BSPLINE control points); arcs contribute points every
    :func:`reference_step_mm` along the programmed circle, since the CAM intent of an arc is
    the arc itself.  Dwell and stop blocks contribute nothing; consecutive equal points are
    one point.
    """
    skip, arc = (Motion.DWELL, Motion.STOP), (Motion.ARC_CW, Motion.ARC_CCW)
    code = {m: 0 if m in skip else 2 if m in arc else 1 for m in Motion}
    all_blocks = program.blocks
    n_blocks = len(all_blocks)
    # per block: 0 skipped (no programmed point), 1 end point, 2 arc
    kind = np.fromiter((0 if sp is not None and not sp.has_point else code[m]
                        for m, sp in zip(map(attrgetter("motion"), all_blocks), map(attrgetter("spline"), all_blocks))),
                       np.int8, n_blocks)
    step = reference_step_mm(path.length_mm)
    # every kept block gives its end point; an arc gives points every `step` along it before that
    blocks = np.flatnonzero(kind)
    is_arc = kind[blocks] == 2
    s0 = np.asarray(path.block_s_mm, dtype=float)[blocks]
    s1 = np.asarray(path.block_end_s_mm, dtype=float)[blocks]
    count = np.where(is_arc, np.maximum(2, np.ceil((s1 - s0) / step).astype(np.int64) + 1) - 1, 1)
    owner = np.repeat(np.arange(blocks.size), count)
    k = np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count) + 1  # 1 … count per block
    frac = k / np.repeat(count, count)
    on_arc = is_arc[owner]
    ends = np.fromiter(chain.from_iterable(map(attrgetter("end_mm"), all_blocks)), float,
                       3 * n_blocks).reshape(-1, 3)[blocks]
    pts = ends[owner]
    if on_arc.any():
        s = s0[owner[on_arc]] + frac[on_arc] * (s1 - s0)[owner[on_arc]]
        pts[on_arc] = path.evaluate(np.clip(s, 0.0, path.length_mm), 0)[0]
    line_of = np.asarray(path.block_line, dtype=np.int64)[blocks]  # the blocks' NC lines
    pts = np.vstack([np.asarray(path.start_mm, dtype=float)[None, :], pts])
    lines = np.concatenate([[path.blocks[0].line if path.blocks else 0], line_of[owner]])
    keep = np.r_[True, np.any(np.abs(np.diff(pts, axis=0)) > 1e-12, axis=1)]
    if with_s:
        s_end = np.repeat(s1, count)
        if on_arc.any():
            s_end[on_arc] = s
        return pts[keep], lines[keep], np.concatenate([[0.0], s_end])[keep]
    return pts[keep], lines[keep]


@dataclass(frozen=True, slots=True)
class PlannedSlowZone:
    """A stretch where the planned feed is below ``SLOW_FEED_RATIO`` of the programmed feed and
    one limit holds it (see :func:`slowest_zones`).

    ``s_start_mm``/``s_end_mm``: its ends on the path, mm; ``min_feed_ratio``: the lowest planned
    / programmed feed in it; ``binding_limit``/``axis``: the limit that holds the speed there (a
    ``LimitReason`` name; axis "" when not per axis); ``lines``: first and last NC line;
    ``duration_s``: the plan's time through it, s; ``lost_s``: that time minus the time at the
    programmed feed, ∫ (1/v − 1/F) ds over the zone, s.
    """

    s_start_mm: float
    s_end_mm: float
    min_feed_ratio: float
    binding_limit: str
    axis: str
    lines: tuple[int, int]
    duration_s: float
    lost_s: float

    def to_dict(self) -> dict[str, Any]:
        """The zone as in ``metrics.json`` ``slowest_zones`` (mm, s, NC lines [first, last])."""
        return {"s_start_mm": self.s_start_mm, "s_end_mm": self.s_end_mm, "min_feed_ratio": self.min_feed_ratio,
                "binding_limit": self.binding_limit, "axis": self.axis, "lines": list(self.lines),
                "duration_s": self.duration_s, "lost_s": self.lost_s}


def plan_time_at(plan: FeedPlan, s_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The plan's time t (s) and speed v (mm/s) where it passes the non-decreasing arc lengths
    ``s_mm`` (N,) mm, each (N,).

    Each s lies in a constant-jerk piece of the plan (the last one starting at or before it);
    the piece's cubic s0 + v0·τ + a0·τ²/2 + j·τ³/6 = s, which never decreases in τ, is solved
    for τ in [0, duration] by Newton steps kept inside a shrinking bracket (a bisection when a
    step would leave it), to rounding.  At a point where the plan stands (v = 0) the time is
    when it leaves.
    """
    s = np.asarray(s_mm, dtype=float)
    k = np.clip(searchsorted_sorted(plan.s0_mm, s, side="right") - 1, 0, plan.s0_mm.size - 1)
    s0, v0, a0, j = (np.take(x, k) for x in (plan.s0_mm, plan.v0_mm_s, plan.a0_mm_s2, plan.j_mm_s3))
    dur = np.take(plan.piece_duration_s, k)
    d = s - s0

    def moved(i, tau):
        return tau * (v0[i] + tau * (0.5 * a0[i] + j[i] * tau * (1.0 / 6.0)))

    def speed(i, tau):
        return v0[i] + tau * (a0[i] + 0.5 * j[i] * tau)

    everything = np.arange(s.size)
    at_end = moved(everything, dur)
    tau = np.where(at_end > 0.0, np.clip(d / np.where(at_end > 0.0, at_end, 1.0), 0.0, 1.0) * dur, 0.0)
    tau = np.where(d >= at_end, dur, tau)
    lo, hi = np.zeros(s.size), dur.copy()
    tol_mm = 1e-13 * max(1.0, float(plan.length_mm))
    todo = np.flatnonzero((d > 0.0) & (d < at_end))
    for _ in range(200):  # Newton converges in a few steps; the bracket halves at worst
        if todo.size == 0:
            break
        x = tau[todo]
        g = moved(todo, x) - d[todo]
        above = g > 0.0
        hi[todo] = np.where(above, x, hi[todo])
        lo[todo] = np.where(above, lo[todo], x)
        v = speed(todo, x)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = x - g / v
        inside = (step > lo[todo]) & (step < hi[todo])
        nxt = np.where(inside, step, 0.5 * (lo[todo] + hi[todo]))
        keep = (np.abs(g) > tol_mm) & (hi[todo] - lo[todo] > 1e-15 * (1.0 + x))
        todo = todo[keep]  # the others keep their τ
        tau[todo] = nxt[keep]
    t = np.take(plan.t0_s, k) + tau
    v = np.maximum(speed(everything, tau), 0.0)
    return t, v


def binding_sample(v_mm_s: np.ndarray) -> np.ndarray:
    """For each sample (N,) of a planned speed v (N,) along the path: the sample whose limit
    holds its speed, (N,) indices.

    The speed at a sample is its own limit's at the bottom of a valley of v (v[i−1] >= v[i] <=
    v[i+1], flat stretches included: where the plan rides a limit); while braking (v falls to
    the next sample) it is held by the next bottom, which it brakes for; while accelerating
    (v rose from the previous sample) by the previous bottom, which it comes from.
    """
    n = v_mm_s.size
    d = np.diff(v_mm_s)
    falls = np.concatenate([d < 0.0, [False]])
    rose = np.concatenate([[False], d > 0.0])
    bottom = ~falls & ~rose
    idx = np.arange(n)
    prev = np.maximum.accumulate(np.where(bottom, idx, -1))  # the last bottom at or before i (−1: none)
    nxt = np.minimum.accumulate(np.where(bottom, idx, n)[::-1])[::-1]  # the first at or after (n: none)
    out = np.where(falls & (nxt < n), nxt, np.where(rose & (prev >= 0), prev, idx))
    # (a falling sample without a bottom after it, or a rising one without one before, cannot
    # occur on a plan that starts and ends at rest; it would keep its own limit)
    return out


def slowest_zones(plan: FeedPlan, samples: PathSamples, count: int = SLOWEST_ZONES) -> tuple[PlannedSlowZone, ...]:
    """The ``count`` zones of the plan that lose the most time against the programmed feed, each
    with the limit that holds the speed there.

    On every planner sample (whatever the program length) the plan's speed v and time are taken
    exactly (:func:`plan_time_at`); a sample is slow where v < ``SLOW_FEED_RATIO`` · F.  Each
    sample is held by the limit of the sample :func:`binding_sample` names (the velocity-limit
    curve's reason there: a stop only where the path stops — both ends, exact stops, M0,
    dwells, rapid/feed changes —, the look-ahead where its cap holds the speed, …).  A zone is
    a maximal run of slow samples held by one limit (so a slow stretch spanning the whole
    program is split into its start, what holds it in between, and its end).  Each sample owns
    half of each neighbouring interval (trapezoidal weights): the zone's time is Σ w_t and its
    lost time Σ (w_t − w_s / F); zones are ranked by lost time, largest first.
    """
    vl = plan.limit
    s = vl.s_mm
    t, v = plan_time_at(plan, s)
    prog = samples.feed_mm_s
    ratio = np.where(prog > 0, v / np.where(prog > 0, prog, 1.0), 1.0)
    slow = ratio < SLOW_FEED_RATIO
    if not slow.any():
        return ()
    held_by = binding_sample(v)
    reason = np.asarray(vl.reason, dtype=np.int64)[held_by]
    w_t, w_s = interval_weights(t), interval_weights(s)
    lost = w_t - np.where(prog > 0, w_s / np.where(prog > 0, prog, 1.0), 0.0)
    # runs of slow samples, split where the holding limit changes
    cut = np.concatenate([[True], (reason[1:] != reason[:-1]) | (slow[1:] != slow[:-1])])
    start_all = np.flatnonzero(cut & slow)
    group = np.cumsum(cut) - 1  # run id of every sample (runs of equal reason or slow-ness)
    run_of = group[start_all]
    stop_all = np.searchsorted(group, run_of, side="right")
    total = np.concatenate([[0.0], np.cumsum(lost)])  # prefix sums: a run's lost time in O(1)
    lost_run = total[stop_all] - total[start_all]
    order = np.argsort(-lost_run, kind="stable")[:count]
    zones = []
    for z in order:  # one iteration per reported zone
        a, b = int(start_all[z]), int(stop_all[z])
        k = a + int(np.argmin(ratio[a:b]))
        h = int(held_by[k])
        zone_lines = samples.line[a:b]
        zones.append(PlannedSlowZone(
            s_start_mm=float(s[a]), s_end_mm=float(s[b - 1]), min_feed_ratio=float(ratio[k]),
            binding_limit=LimitReason(int(reason[k])).name.lower(),
            axis="xyz"[int(vl.axis[h])] if vl.axis[h] >= 0 else "",
            lines=(int(zone_lines.min()), int(zone_lines.max())),
            duration_s=float(w_t[a:b].sum()), lost_s=float(lost_run[z])))
    return tuple(zones)


def _position_any_order(path: Path):
    """r(s) for any s, (n, 3) mm; a non-decreasing s (the Newton steps of the contour error, in
    time order) takes the path's merged lookup (same values)."""
    def at(s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        ordered = s.ndim == 1 and (s.size < 2 or bool(np.all(s[1:] >= s[:-1])))
        return path.evaluate(s, 0, sorted_input=ordered)[0]
    return at


def exact_measures(program: NcProgram, path: Path, samples: PathSamples, plan: FeedPlan, cycles: CycleRun,
                   dwell_s: float, cam: CamPolyline | None = None) -> tuple[RunMeasures, int]:
    """The exact measures of one run (Er, contour, total error, slowdown, surface proxies,
    curvature continuity) and the stride k in IPO cycles of the rows they were taken on.

    ``cam``: the reference polyline ``(points (K, 3) mm, lines (K,))``; default: the program's
    own programmed points (:func:`cam_points`).
    """
    traj, response = cycles.trajectory, cycles.response
    n = traj.t_s.size
    step = max(1, int(np.ceil((n - 1) / MAX_EXACT_SAMPLES)))  # (+ the last row: decimated runs keep it)
    idx = np.arange(0, n, step)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    vl = plan.limit
    s_run = traj.s_mm[idx]  # non-decreasing: the lookups below merge instead of searching
    binding = vl.reason[np.clip(searchsorted_sorted(vl.s_mm, s_run), 0, vl.s_mm.size - 1)]
    run = RunArrays(
        t_s=traj.t_s[idx] if step * cycles.stride == 1 else np.arange(idx.size) * traj.cycle_s * step * cycles.stride,
        s_mm=s_run,
        pos_mm=traj.pos_mm[idx], feed_mm_s=traj.feed_mm_s[idx], line=traj.line[idx],
        act_mm=response.actual_mm[idx], feed_prog_mm_s=samples.feed_at_sorted(s_run),
        binding=binding, names={int(r): r.name.lower() for r in LimitReason},
        rapid=path.rapid_at(s_run, sorted_input=True), path_acc_mm_s2=traj.path_accel_mm_s2[idx], dwell_s=dwell_s,
    )
    ref_s = path.sample_s(reference_step_mm(path.length_mm))
    ref_pos = path.evaluate(ref_s, 0, sorted_input=True)[0]
    path_curve = Curve.from_samples(ref_s, ref_pos, path.line_at(ref_s, sorted_input=True),
                                    evaluate=_position_any_order(path))
    points, lines, cam_s = (*cam, None) if cam is not None else cam_points(program, path, with_s=True)
    curvature = (samples.s_mm, samples.curvature, samples.block, samples.line, samples.tangent)
    measures = measure_run(run, path=path_curve, cam=Curve.from_points(points, lines), curvature=curvature,
                           cam_s_mm=cam_s)
    return measures, step * cycles.stride


@dataclass(frozen=True, eq=False)
class RunReport:
    """The numbers of one run (``to_dict()`` is ``metrics.json``, key for key).

    Contour error, two measures:

    * ``max/rms/p95_contour_error_mm``: the exact distance of the actual position to the
      commanded path near its own place on it (within ± 3 R of arc length of the commanded s,
      R its distance to the path point there: the global distance unless the path comes back
      near the tool by another pass, :func:`controller.nearest.project_local`; Er and the total
      error likewise), over the exactly measured samples: every IPO cycle up to
      ``MAX_EXACT_SAMPLES`` cycles, every ``exact_measure_stride``-th (and the last) above;
      ``exact_measure_stride`` is 1 when every cycle is measured.
    * ``max/rms_contour_error_first_order_mm``: the part of the following error normal to the
      commanded velocity (:func:`controller.ipo.loop.contour_error_first_order`), over every
      IPO cycle, always; ``contour_first_order_mm`` holds it at the rows the run kept.

    Attributes
    ----------
    cycle_time_s, nominal_time_s : float
        Time of the last set-point, and Σ Δs / programmed feed over the planner samples plus the
        dwells, s.
    path_length_mm : float
    time_share_below_50pct, time_share_below_90pct : float
        Share of the moving IPO cycles below 50 % / 90 % of the programmed feed.
    max_following_error_per_axis_mm : tuple of 3 float
        Largest |commanded − actual| per axis over every IPO cycle, mm.
    limits : LimitReport
        The limit checks over every IPO cycle (``controller.ipo.limits``): ``limit_violations``
        (cycles no machine rule allows), ``limit_exemptions`` (cycles per rule), the details
        (``violations``) and ``axis_limit_use`` (largest |value| / axis limit per quantity, no
        rule applied) with where it occurs (``axis_limit_use_at``).
    blocks : int
        NC blocks of the program.
    dwell_time_s, ipo_cycle_s : float
    profile : Profile
    ipo_cycles : int
        IPO cycles of the run (dwell holds included).
    slowest_zones : tuple of PlannedSlowZone
    reference_time_s : float or None
        toppra time-optimal lower bound plus the dwells, s (None without ``reference``).
    measures : RunMeasures
        Every exact measure (profiles for plots and reports; ``to_dict`` flattens their
        headline numbers and adds their summary under ``"analysis"``).
    cycle_time_by_category_s : dict
        The cycle time by category (feed, rapid, tool_change, spindle, dwell, other), s,
        from the set-point rows (:mod:`controller.analysis.categories`).
    reference_failure : str or None
        Why the requested reference has no time (toppra found no parameterisation of a
        section); ``metrics.json`` then has ``reference_time_s: null`` and this text.
    """

    cycle_time_s: float
    nominal_time_s: float
    path_length_mm: float
    time_share_below_50pct: float
    time_share_below_90pct: float
    max_contour_error_mm: float
    rms_contour_error_mm: float
    p95_contour_error_mm: float
    exact_measure_stride: int
    max_contour_error_first_order_mm: float
    rms_contour_error_first_order_mm: float
    contour_first_order_mm: np.ndarray
    max_following_error_per_axis_mm: tuple[float, float, float]
    limits: LimitReport
    blocks: int
    dwell_time_s: float
    profile: Profile
    ipo_cycle_s: float
    ipo_cycles: int
    slowest_zones: tuple[PlannedSlowZone, ...]
    reference_time_s: float | None
    measures: RunMeasures
    cycle_time_by_category_s: dict[str, float]
    reference_failure: str | None = None

    @classmethod
    def from_run(cls, program: NcProgram, path: Path, samples: PathSamples, plan: FeedPlan, cycles: CycleRun,
                 dwell_s: float, reference_time_s: float | None = None,
                 cam: CamPolyline | None = None, reference_failure: str | None = None) -> "RunReport":
        """Measure one run (``reference_time_s``: the toppra bound without the dwells, s;
        ``cam``: the CAM polyline, see :func:`exact_measures`; ``reference_failure``: why a
        requested reference has no time)."""
        measures, stride = exact_measures(program, path, samples, plan, cycles, dwell_s, cam)
        contour = measures.contour.stats()
        nominal = float(np.sum(np.diff(samples.s_mm) / samples.feed_mm_s[:-1])) + dwell_s
        return cls(
            cycle_time_s=cycles.cycle_time_s, nominal_time_s=nominal, path_length_mm=float(path.length_mm),
            time_share_below_50pct=cycles.time_share_below_50pct,
            time_share_below_90pct=cycles.time_share_below_90pct,
            max_contour_error_mm=float(contour.max_mm), rms_contour_error_mm=float(contour.rms_mm),
            p95_contour_error_mm=float(contour.p95_mm), exact_measure_stride=stride,
            max_contour_error_first_order_mm=cycles.max_contour_first_order_mm,
            rms_contour_error_first_order_mm=cycles.rms_contour_first_order_mm,
            contour_first_order_mm=cycles.contour_first_order_mm,
            max_following_error_per_axis_mm=tuple(float(v) for v in cycles.max_following_per_axis_mm),
            limits=cycles.limits, blocks=len(program.blocks), dwell_time_s=dwell_s, profile=plan.profile,
            ipo_cycle_s=cycles.trajectory.cycle_s, ipo_cycles=cycles.n_rows,
            slowest_zones=slowest_zones(plan, samples),
            reference_time_s=None if reference_time_s is None else float(reference_time_s) + dwell_s,
            measures=measures,
            cycle_time_by_category_s=time_by_category(path, plan, cycles.trajectory.cycle_s),
            reference_failure=reference_failure,
        )

    @property
    def violations(self) -> tuple[LimitViolation, ...]:
        """One entry per (axis, quantity) with a violation (``limits.violations``)."""
        return self.limits.violations

    @property
    def slowdown(self) -> float:
        """Cycle time over nominal time (NaN for a zero nominal time)."""
        return self.cycle_time_s / self.nominal_time_s if self.nominal_time_s > 0 else float("nan")

    @property
    def max_following_error_mm(self) -> float:
        """The largest following error of any axis over every IPO cycle, mm."""
        return max(self.max_following_error_per_axis_mm)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-able metrics (``metrics.json``): mm, s, per-axis lists."""
        out: dict[str, Any] = {
            "cycle_time_s": self.cycle_time_s,
            "nominal_time_s": self.nominal_time_s,
            "path_length_mm": self.path_length_mm,
            "slowdown": self.slowdown,
            "time_share_below_50pct": self.time_share_below_50pct,
            "time_share_below_90pct": self.time_share_below_90pct,
            "max_contour_error_mm": self.max_contour_error_mm,
            "rms_contour_error_mm": self.rms_contour_error_mm,
            "p95_contour_error_mm": self.p95_contour_error_mm,
            "exact_measure_stride": self.exact_measure_stride,
            "max_contour_error_first_order_mm": self.max_contour_error_first_order_mm,
            "rms_contour_error_first_order_mm": self.rms_contour_error_first_order_mm,
            "max_following_error_mm": self.max_following_error_mm,
            "max_following_error_per_axis_mm": list(self.max_following_error_per_axis_mm),
            "limit_violations": self.limits.violation_cycles,
            "limit_exemptions": self.limits.exemption_counts,
            "violations": [v.to_dict() for v in self.violations],
            "axis_limit_use": {u.quantity: u.ratio for u in self.limits.use},
            "axis_limit_use_at": {u.quantity: u.where() for u in self.limits.use},
            "blocks": self.blocks,
            "dwell_time_s": self.dwell_time_s,
            "cycle_time_by_category_s": dict(self.cycle_time_by_category_s),
            "profile": self.profile.value,
            "ipo_cycle_s": self.ipo_cycle_s,
            "ipo_cycles": self.ipo_cycles,
            "slowest_zones": [z.to_dict() for z in self.slowest_zones],
        }
        if self.reference_time_s is not None:
            out["reference_time_s"] = self.reference_time_s
            out["cycle_time_over_reference"] = self.cycle_time_s / self.reference_time_s
        elif self.reference_failure is not None:  # asked for, but toppra could not give it
            out["reference_time_s"] = out["cycle_time_over_reference"] = None
            out["reference_failure"] = self.reference_failure
        m = self.measures
        for key, profile in (("er", m.interpolation), ("total", m.total)):
            if profile is not None:
                st = profile.stats()
                out[f"max_{key}_error_mm"] = float(st.max_mm)
                out[f"rms_{key}_error_mm"] = float(st.rms_mm)
                out[f"p95_{key}_error_mm"] = float(st.p95_mm)
        sd, sf = m.slowdown, m.surface
        out["feed_dips"] = int(sd.dips.count)
        out["length_share_below_90pct"] = float(sd.length_share_below_90)
        out["cruise_feed_cv"] = float(sf.feed_cv) if np.isfinite(sf.feed_cv) else None
        out["axis_acc_rms_mm_s2"] = float(sf.acc_rms_norm_mm_s2)
        out["axis_jerk_rms_mm_s3"] = float(sf.jerk_rms_norm_mm_s3)
        out["acc_sign_changes"] = int(sum(sf.acc_sign_changes))
        if m.curvature is not None:
            out["curvature_jumps"] = int(m.curvature.n_curvature_jumps)
            out["tangent_breaks"] = int(m.curvature.n_tangent_breaks)
        out["analysis"] = to_jsonable(m.summary())
        return out
