"""Time-optimal reference: PathSamples + PlannerLimits -> ReferenceResult (toppra lower bound).

The yardstick for the feed planner: the acceleration-limited time-optimal parameterisation of
the same path with the same axis limits (TOPP-RA), no jerk limit, no acceleration split, no
look-ahead buffer, so its time is a lower bound of what any planner can do.

* Path: a toppra ``AbstractGeometricPath`` that returns the samples' r, T and K exactly at the
  grid points (toppra evaluates constraints only there; off-grid queries are interpolated), so
  no spline fit is needed and corners stay where they are.
* Grid: the PathSamples grid itself (toppra's automatic grid is far too coarse in mm).
* Constraints: per axis |T_i·ṡ| <= vmax_i (toppra's joint velocity constraint), per axis
  |T_i·s̈ + K_i·ṡ²| <= a_i (joint acceleration, collocation), and a path speed cap per grid
  point with the programmed feed, the IPO chord error and the knee rule.
* Stops split the path: each section is solved rest to rest.  Knees are speed caps at their
  sample (constraints only act at grid points, as in the planner).

Reported ``reference_time_s``: per grid interval the shortest time from toppra's speeds at
its two ends under the acceleration limit (at most toppra's own 2·Δs/(ṡ_k + ṡ_k+1)), summed
over all sections.  When toppra finds no parameterisation of a section (a solver failure of
the reference, not a fault of the program), there is no bound: ``reference_time_s`` is None,
that section's speeds are NaN, ``failure`` names its NC line, and a ``ReferenceWarning`` says so.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import toppra
import toppra.algorithm as algo
import toppra.constraint as constraint
from toppra.constraint.linear_constraint import LinearConstraint

from controller.planner.types import PathSamples, PlannerLimits
from controller.planner.velocity_limit import apply_knee_caps, feed_cap

toppra.setup_logging("WARNING")


@dataclass(frozen=True, slots=True, eq=False)
class ReferenceResult:
    """toppra reference: time (s; None when toppra failed on a section), and speed at every
    sample (mm/s, shape (N,); NaN on a failed section), ``failure``: what failed, or None."""

    reference_time_s: float | None
    s_mm: np.ndarray
    v_mm_s: np.ndarray
    failure: str | None = None


class ReferenceWarning(UserWarning):
    """The toppra reference could not be computed (no ``reference_time_s``); the run itself is valid."""


class SampledPath(toppra.interpolator.AbstractGeometricPath):
    """A toppra path from samples: exact r, T, K at the grid, linear in between."""

    def __init__(self, s_mm: np.ndarray, pos_mm: np.ndarray, tangent: np.ndarray, curvature: np.ndarray):
        self._s = s_mm
        self._values = (pos_mm, tangent, curvature)

    def __call__(self, path_positions, order: int = 0):
        ss = np.atleast_1d(np.asarray(path_positions, dtype=float))
        values = self._values[order] if order < 3 else np.zeros_like(self._values[0])
        k = np.clip(np.searchsorted(self._s, ss), 0, self._s.size - 1)
        exact = self._s[k] == ss
        if np.all(exact):
            out = values[k]
        else:
            out = np.column_stack([np.interp(ss, self._s, values[:, i]) for i in range(values.shape[1])])
        return out[0] if np.ndim(path_positions) == 0 else out

    @property
    def dof(self) -> int:
        return 3

    @property
    def path_interval(self):
        return np.array([self._s[0], self._s[-1]])


class PathSpeedConstraint(LinearConstraint):
    """ṡ <= v_cap at every grid point (x = ṡ² bounded per grid point)."""

    def __init__(self, v_cap_mm_s: np.ndarray):
        super().__init__()
        self.v_cap_mm_s = np.asarray(v_cap_mm_s, dtype=float)
        self.dof = 3

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        xbound = np.column_stack([np.zeros(gridpoints.size), self.v_cap_mm_s**2])
        return None, None, None, None, None, None, xbound


def _speed_caps(samples: PathSamples, limits: PlannerLimits) -> np.ndarray:
    """Feed, chord error and knee caps at every sample (mm/s)."""
    v = feed_cap(samples)
    kappa = np.linalg.norm(samples.curvature, axis=1)
    with np.errstate(divide="ignore"):
        v = np.minimum(v, np.sqrt(8.0 * limits.chord_tolerance_mm / kappa) / limits.ipo_cycle_s)
    reason = np.zeros(v.size, dtype=np.int8)
    axis = np.zeros(v.size, dtype=np.int8)
    apply_knee_caps(samples, limits, v, reason, axis)
    return v


def _positions(samples: PathSamples) -> np.ndarray:
    if samples.position_mm is not None:
        return samples.position_mm
    steps = 0.5 * (samples.tangent[1:] + samples.tangent[:-1]) * np.diff(samples.s_mm)[:, None]
    return np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])


def _solve_section(path: SampledPath, grid: np.ndarray, v_cap: np.ndarray,
                   limits: PlannerLimits) -> np.ndarray | None:
    """toppra's speeds ṡ at ``grid`` (mm/s) for one rest-to-rest section, or None if it finds none."""
    cons = [
        constraint.JointVelocityConstraint(np.asarray(limits.v_max_mm_s)),
        constraint.JointAccelerationConstraint(
            np.asarray(limits.a_max_mm_s2), discretization_scheme=constraint.DiscretizationType.Collocation
        ),
        PathSpeedConstraint(v_cap),
    ]
    instance = algo.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel")
    _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    if sd is None or np.any(~np.isfinite(sd)):
        return None
    return np.maximum(sd, 0.0)


def reference_time(samples: PathSamples, limits: PlannerLimits) -> ReferenceResult:
    """Acceleration-limited time-optimal lower bound of the cycle time (toppra).

    Parameters
    ----------
    samples : PathSamples
        The path; its grid is used as the toppra grid (``position_mm`` is used if present,
        else positions are integrated from the tangent).
    limits : PlannerLimits
        Axis velocity and acceleration limits, IPO cycle, chord tolerance, knee factor.

    Returns
    -------
    ReferenceResult
        ``reference_time_s`` and the reference speed at every sample; None and NaN (with a
        ``ReferenceWarning``) if toppra fails on a section.
    """
    s = samples.s_mm
    v_cap = _speed_caps(samples, limits)
    pos = _positions(samples)
    cuts = np.unique(np.concatenate([[0, s.size - 1], samples.stop_index]))
    v = np.zeros(s.size)
    failed: list[int] = []
    for i0, i1 in zip(cuts[:-1], cuts[1:]):
        if i1 - i0 < 2:  # two samples between stops: bang-bang below, no toppra problem to solve
            continue
        sl = slice(i0, i1 + 1)
        # toppra wants the grid to span the path's interval: one path per section between stops
        section = SampledPath(s[sl], pos[sl], samples.tangent[sl], samples.curvature[sl])
        sd = _solve_section(section, s[sl], v_cap[sl], limits)
        if sd is None:
            failed.append(int(samples.line[i0]))
            v[sl] = np.nan
            continue
        v[sl] = sd
        v[i0] = v[i1] = 0.0
    if failed:
        lines = ", ".join(str(x) for x in failed)
        failure = f"toppra found no parameterisation of the section(s) starting at NC line(s) {lines}: no reference time"
        warnings.warn(failure, ReferenceWarning, stacklevel=2)
        v.setflags(write=False)
        return ReferenceResult(None, s, v, failure)
    dt = _interval_times(np.diff(s), v[:-1], v[1:], _interval_accel(samples, limits, v_cap),
                         np.maximum(v_cap[:-1], v_cap[1:]))
    v.setflags(write=False)
    return ReferenceResult(float(np.sum(dt)), s, v)


def _interval_accel(samples: PathSamples, limits: PlannerLimits, v_cap: np.ndarray) -> np.ndarray:
    """Highest path acceleration |s̈| any motion may have on each interval (N-1,), mm/s²: with
    |s̈·T_i| <= a_i + v²·|K_i| and v at most the higher cap of its two samples, the minimum over
    the axes of (a_i + v²·|K_i|)/|T_i| at both samples, the larger of the two."""
    t_abs = np.maximum(np.abs(samples.tangent), 1e-300)
    v_hi = np.maximum(v_cap[:-1], v_cap[1:])
    a = np.asarray(limits.a_max_mm_s2)
    k_abs = np.abs(samples.curvature)
    with np.errstate(over="ignore", invalid="ignore"):
        left = np.min((a + (v_hi**2)[:, None] * k_abs[:-1]) / t_abs[:-1], axis=1)
        right = np.min((a + (v_hi**2)[:, None] * k_abs[1:]) / t_abs[1:], axis=1)
    return np.maximum(left, right)


def _interval_times(ds: np.ndarray, v0: np.ndarray, v1: np.ndarray, a: np.ndarray, v_top: np.ndarray) -> np.ndarray:
    """Shortest time over each interval (N-1,) from speed v0 to v1 (toppra's at the grid
    points) with |s̈| <= a and speed <= v_top: accelerate to the peak that fits, cruise, brake.

    toppra's own Σ 2·Δs/(v0 + v1) takes v² linear in s, which is slower than that where a
    ramp is shorter than one grid step (a stop at 10 mm/s needs 0.02 mm at 3 m/s² on a 0.25 mm
    grid); this keeps the reference a lower bound there.
    """
    v_top = np.maximum(v_top, np.maximum(v0, v1))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        peak = np.sqrt(np.minimum(v_top**2, 0.5 * (v0**2 + v1**2) + a * ds))
        peak = np.maximum(peak, np.maximum(v0, v1))
        d_ramps = (2.0 * peak**2 - v0**2 - v1**2) / (2.0 * a)
        cruise = np.where(peak > 0.0, np.maximum(ds - d_ramps, 0.0) / peak, 0.0)
        t = (2.0 * peak - v0 - v1) / a + cruise
        vsum = v0 + v1
        linear = np.where(vsum > 0.0, 2.0 * ds / vsum, np.inf)
    return np.minimum(t, linear)
