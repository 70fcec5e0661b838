"""Analysis: the arrays of one run -> every measure (``RunArrays`` -> ``RunMeasures``).

One entry point for the simulation: fill a :class:`RunArrays` from the interpolator and the
drive model, give the controller path and the CAM polyline as :class:`Curve`, and call
:func:`measure_run`.  ``RunMeasures.summary()`` is the JSON-ready dict for ``metrics.json`` and
:func:`~controller.analysis.tables.comparison_table`; the profiles stay available for plots.

    run = RunArrays(t_s, s_mm, pos_mm, feed_mm_s, line, act_mm, feed_prog_mm_s, binding,
                    names={int(r): r.name for r in LimitReason}, rapid=rapid)
    path_curve = Curve.from_samples(*path.sample(0.05), evaluate=lambda s: path.evaluate(s, 0)[0])
    cam = Curve.from_points(programmed_points_mm, programmed_lines)
    measures = measure_run(run, path=path_curve, cam=cam)
    write_json(outdir / "metrics.json", measures.summary())

Which measure needs what (every distance a local nearest point, see :func:`measure_run`): Er
needs ``path`` and ``cam``; the contour error needs ``act_mm`` (against
``path`` if given, else against the set-point polyline); the total error needs ``act_mm`` and
``cam``; curvature continuity needs ``curvature`` (path samples).  Missing inputs give None.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.analysis._arrays import readonly
from controller.analysis.error_profiles import (
    ErrorProfile, FollowingError, contour_error, following_error, local_deviation, merge_profiles,
)
from controller.analysis.slowdown import Slowdown, slowdown
from controller.analysis.surface import (
    CurvatureContinuity, SurfaceProxies, curvature_continuity, surface_proxies,
)
from controller.nearest import Curve, Projection, ordered_homes, project_local



@dataclass(frozen=True, slots=True, eq=False)
class RunArrays:
    """The per-IPO-cycle arrays of a run (N samples; read-only copies).

    Attributes
    ----------
    t_s, s_mm : ndarray, shape (N,)
        Time (s, uniform IPO cycle) and commanded path position (mm, non-decreasing).
    pos_mm : ndarray, shape (N, 3)
        Commanded positions, mm.
    feed_mm_s : ndarray, shape (N,)
        Path feed ds/dt, mm/s.
    line : ndarray of int, shape (N,)
        NC line.
    act_mm : ndarray, shape (N, 3) or None
        Actual positions from the drive model, mm.
    feed_prog_mm_s : ndarray, shape (N,)
        Programmed feed (× override; the rapid rate on G0), mm/s.
    binding : ndarray of int, shape (N,) or None
        Binding-limit code; ``names`` maps code -> name.
    names : dict of int to str
    rapid : ndarray of bool, shape (N,) or None
        G0 samples.
    path_acc_mm_s2 : ndarray, shape (N,) or None
        Path acceleration, mm/s² (kept for plots; not used by the measures).
    dwell_s : float
        Programmed dwell time, s (part of the nominal time).
    """

    t_s: np.ndarray
    s_mm: np.ndarray
    pos_mm: np.ndarray
    feed_mm_s: np.ndarray
    line: np.ndarray
    act_mm: np.ndarray | None = None
    feed_prog_mm_s: np.ndarray | None = None
    binding: np.ndarray | None = None
    names: dict[int, str] = field(default_factory=dict)
    rapid: np.ndarray | None = None
    path_acc_mm_s2: np.ndarray | None = None
    dwell_s: float = 0.0

    def __post_init__(self) -> None:
        n = np.shape(self.t_s)[0] if np.ndim(self.t_s) == 1 else -1
        if n < 4:
            raise ValueError(f"RunArrays.t_s must be 1-D with N >= 4 samples, got shape {np.shape(self.t_s)}")
        spec = {"t_s": (float, (n,)), "s_mm": (float, (n,)), "pos_mm": (float, (n, 3)),
                "feed_mm_s": (float, (n,)), "line": (np.int64, (n,)), "act_mm": (float, (n, 3)),
                "feed_prog_mm_s": (float, (n,)), "binding": (np.int64, (n,)), "rapid": (bool, (n,)),
                "path_acc_mm_s2": (float, (n,))}
        for name, (dtype, shape) in spec.items():
            value = getattr(self, name)
            if value is None:
                continue
            array = np.array(value, dtype=dtype)
            if array.shape != shape:
                raise ValueError(f"RunArrays.{name}: expected shape {shape}, got {array.shape}")
            object.__setattr__(self, name, readonly(array))
        if self.feed_prog_mm_s is None:
            raise ValueError("RunArrays.feed_prog_mm_s is required (the programmed feed per sample)")
        if np.any(np.diff(self.s_mm) < -1e-9):
            raise ValueError("RunArrays.s_mm must be non-decreasing")
        object.__setattr__(self, "names", {int(k): str(v) for k, v in dict(self.names).items()})


@dataclass(frozen=True, slots=True, eq=False)
class RunMeasures:
    """Every measure of a run; None where the inputs were missing.

    Attributes
    ----------
    interpolation : ErrorProfile or None
        ``Er`` along the controller path.
    contour : ErrorProfile or None
        Contour error along the commanded s.
    total : ErrorProfile or None
        Actual vs CAM along the commanded s.
    following : FollowingError or None
    slowdown : Slowdown
    surface : SurfaceProxies
    curvature : CurvatureContinuity or None
    """

    interpolation: ErrorProfile | None
    contour: ErrorProfile | None
    total: ErrorProfile | None
    following: FollowingError | None
    slowdown: Slowdown
    surface: SurfaceProxies
    curvature: CurvatureContinuity | None

    def summary(self, *, n_zones: int = 5) -> dict:
        """JSON-ready nested dict (dataclasses kept; pass through ``to_jsonable``/``write_json``)."""
        sd = self.slowdown
        out: dict = {}
        for key, profile in (("er", self.interpolation), ("contour", self.contour), ("total", self.total)):
            if profile is not None:
                out[key] = profile.stats(n_zones=n_zones)
        if self.following is not None:
            out["following"] = self.following
        out["cycle"] = sd.cycle
        out["feed"] = {
            "time_share_below_50": sd.time_share_below_50, "time_share_below_90": sd.time_share_below_90,
            "length_share_below_50": sd.length_share_below_50, "length_share_below_90": sd.length_share_below_90,
            "dips": {"count": sd.dips.count, "max_depth_r": sd.dips.max_depth_r, "mean_depth_r": sd.dips.mean_depth_r},
            "histogram": sd.histogram, "slowest_zones": sd.slowest_zones,
            "binding_time_share": dict(sd.binding_time_share),
        }
        out["surface"] = self.surface
        if self.curvature is not None:
            c = self.curvature
            out["curvature"] = {"n_joints": c.n_joints, "n_tangent_breaks": c.n_tangent_breaks,
                                "n_curvature_jumps": c.n_curvature_jumps, "max_jump_1_mm": c.max_jump_1_mm,
                                "rms_jump_1_mm": c.rms_jump_1_mm, "worst": c.worst}
        return out


def measure_run(run: RunArrays, *, path: Curve | None = None, cam: Curve | None = None,
                curvature: tuple[np.ndarray, ...] | None = None, cam_s_mm: np.ndarray | None = None,
                contour_window_mm: float | None = None) -> RunMeasures:
    """All measures of one run.

    Every distance (Er, contour, total error) is a **local** nearest point
    (:func:`controller.nearest.project_local`): each query point is searched near its own place
    on the reference, its *home* (an IPO sample: its commanded s; a CAM point: where the path
    passes it; a path sample: the CAM parameter between the homes of its CAM points), within
    ± 3 R of arc length, R being its distance to its home point.  Where the path does not come
    back near itself that is the global nearest point; where it retraces itself (back and forth,
    repeated circles, multi-turn arcs) each sample is measured against its own pass, so the cost
    per sample does not grow with the number of passes.

    Parameters
    ----------
    run : RunArrays
    path : Curve, optional
        The controller path (dense sample, with ``evaluate`` for micron accuracy).
    cam : Curve, optional
        The CAM polyline of the programmed points.
    curvature : tuple, optional
        ``(s_mm (M,), curvature (M, 3), block (M,), line (M,), tangent (M, 3))`` path samples for
        :func:`~controller.analysis.surface.curvature_continuity` (``tangent`` may be None).
    cam_s_mm : ndarray, shape (K,), optional
        The commanded path's s at each CAM vertex (the end of its block: where the controller
        passes the programmed point), mm, non-decreasing: the CAM points' homes.  Default:
        :func:`controller.nearest.ordered_homes` on ``path`` (else on the set-point polyline):
        their global nearest points where those follow the path's order, interpolated between.
    contour_window_mm : float, optional
        Search the commanded path within ± this of the commanded s instead of the local window.

    Returns
    -------
    RunMeasures
    """
    has_act = run.act_mm is not None
    cam_line = cam.as_polyline() if cam is not None else None
    if cam is not None and cam_s_mm is None and (path is not None or has_act):
        on = path if path is not None else Curve.from_samples(run.s_mm, run.pos_mm, run.line)
        cam_s_mm = ordered_homes(cam.pos_mm, on)
    er = cam_on_path = None
    if path is not None and cam is not None:
        er, cam_on_path = local_deviation(path, cam_line, cam_s_mm)
    contour = following = total = None
    if has_act:
        commanded = path if path is not None else Curve.from_samples(run.s_mm, run.pos_mm, run.line)
        contour = contour_error(run.act_mm, commanded, run.s_mm, run.line, window_mm=contour_window_mm)
        following = following_error(run.pos_mm, run.act_mm, run.line)
        if cam is not None:
            total = _total_error(run, cam_line, cam_s_mm, cam_on_path)
    sd = slowdown(run.t_s, run.s_mm, run.feed_mm_s, run.feed_prog_mm_s, run.line, run.binding, run.names,
                  rapid=run.rapid, dwell_s=run.dwell_s)
    sp = surface_proxies(run.t_s, run.pos_mm, run.feed_mm_s, run.feed_prog_mm_s, binding=run.binding,
                         names=run.names, rapid=run.rapid)
    cc = None
    if curvature is not None:
        s_c, k_c, block_c, line_c, tan_c = curvature
        cc = curvature_continuity(s_c, k_c, block_c, line_c, tangent=tan_c)
    return RunMeasures(er, contour, total, following, sd, sp, cc)


def _total_error(run: RunArrays, cam: Curve, cam_s_mm: np.ndarray, cam_on_path: Projection | None) -> ErrorProfile:
    """Two-way actual vs CAM, by local nearest points: each actual sample near the CAM parameter
    of its commanded s (linear between the CAM points' homes), each CAM point on the actual
    polyline (parametrised by the commanded s) near its foot on the path (``cam_on_path``), else
    near its home ``cam_s_mm``."""
    home = np.maximum.accumulate(np.asarray(cam_s_mm, dtype=float))
    actual = Curve.from_samples(run.s_mm, run.act_mm, run.line)
    fwd = project_local(run.act_mm, cam, np.interp(run.s_mm, home, cam.s_mm))
    back = project_local(cam.pos_mm, actual, home if cam_on_path is None else cam_on_path.s_mm)
    return merge_profiles([(run.s_mm, fwd.distance_mm, run.line, fwd.s_mm),
                           (back.s_mm, back.distance_mm, back.line, cam.s_mm)])
