"""Axis budgets along the path: how much path acceleration and jerk the axes allow at a speed.

With a_i = s̈·T_i + v²·K_i and j_i = s⃛·T_i + 3·v·s̈·K_i + v³·Q_i, the path acceleration and
jerk that keep every axis within its limits depend on the speed v (and the jerk budget on the
path acceleration used).  ``velocity_limit`` evaluates these budgets at the speed cap v_lim,
which is valid for any slower motion; the SOFT planner re-evaluates them at the speeds a
profile really has, phase by phase, to give accelerating and braking phases (which run below
v_lim) the budget the curvature does not use there.  Split rules (``PlannerLimits``): with
c = 0 each part alone may use the full axis limit; with c > 0 the curvature terms take at
most c, and the path terms get (1 - c) ("fixed") or what the curvature leaves ("adaptive").

Arrays are stored axis-major, shape (3, N): reductions over the three axes are then three
contiguous element-wise operations instead of a slow short-axis reduction.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from controller.planner.types import PathSamples, PlannerLimits


def min3(x: np.ndarray) -> np.ndarray:
    """Minimum over the first axis of a (3, M) array."""
    return np.minimum(np.minimum(x[0], x[1]), x[2])


def max3(x: np.ndarray) -> np.ndarray:
    """Maximum over the first axis of a (3, M) array."""
    return np.maximum(np.maximum(x[0], x[1]), x[2])


def which3(x: np.ndarray, best: np.ndarray) -> np.ndarray:
    """Axis index (0, 1, 2) where the (3, M) array ``x`` equals ``best`` (M,)."""
    return np.where(x[0] == best, 0, np.where(x[1] == best, 1, 2)).astype(np.int8)


def _col(values) -> np.ndarray:
    return np.asarray(values, dtype=float)[:, None]


@dataclass(frozen=True, slots=True, eq=False)
class AxisBudget:
    """Per-sample geometry |T|, |K|, |Q| (each (3, N)) and the axis limits it is judged by.

    ``a_nominal``, ``j_nominal`` (N,) are the tangent-only path limits and ``k_any`` (N,) marks
    samples with curvature: derived once, so the phase-by-phase queries of the SOFT planner
    gather one (N,) array instead of three (3, N) ones where the curvature plays no part.
    """

    t_abs: np.ndarray
    k_abs: np.ndarray
    q_abs: np.ndarray
    a_max_mm_s2: np.ndarray  # (3, 1)
    j_max_mm_s3: np.ndarray  # (3, 1)
    max_path_jerk_mm_s3: float
    centripetal_share: float
    path_share: float
    adaptive: bool
    a_nominal: np.ndarray
    j_nominal: np.ndarray
    k_any: np.ndarray

    @classmethod
    def from_samples(cls, samples: PathSamples, limits: PlannerLimits) -> "AxisBudget":
        return cls.from_arrays(samples.tangent, samples.curvature, samples.dcurvature, limits)

    @classmethod
    def from_arrays(cls, tangent: np.ndarray, curvature: np.ndarray, dcurvature: np.ndarray,
                    limits: PlannerLimits) -> "AxisBudget":
        """From T, K, Q as (N, 3) arrays."""
        t_abs = np.ascontiguousarray(np.abs(np.asarray(tangent, dtype=float).T))
        k_abs = np.ascontiguousarray(np.abs(np.asarray(curvature, dtype=float).T))
        a_max, j_max = _col(limits.a_max_mm_s2), _col(limits.j_max_mm_s3)
        share = limits.path_share
        with np.errstate(divide="ignore"):
            a_nom = share / max3(t_abs / a_max)
            j_nom = np.minimum(float(limits.max_path_jerk_mm_s3), share / max3(t_abs / j_max))
        return cls(
            t_abs=t_abs,
            k_abs=k_abs,
            q_abs=np.ascontiguousarray(np.abs(np.asarray(dcurvature, dtype=float).T)),
            a_max_mm_s2=a_max,
            j_max_mm_s3=j_max,
            max_path_jerk_mm_s3=float(limits.max_path_jerk_mm_s3),
            centripetal_share=limits.centripetal_share,
            path_share=share,
            adaptive=limits.adaptive_split,
            a_nominal=a_nom,
            j_nominal=j_nom,
            k_any=max3(k_abs) > 0.0,
        )

    def at(self, idx: np.ndarray):
        """The budget of the samples ``idx`` alone (M,): its queries with ``idx = None`` give
        the same numbers as this one's with ``idx``, without gathering the geometry again (the
        adaptive split uses all of it; the fixed one only the curved samples', gathered per query)."""
        if not self.adaptive:
            return _FixedAt(self, idx)
        return replace(
            self,
            t_abs=np.take(self.t_abs, idx, axis=1),
            k_abs=np.take(self.k_abs, idx, axis=1),
            q_abs=np.take(self.q_abs, idx, axis=1),
            a_nominal=np.take(self.a_nominal, idx),
            j_nominal=np.take(self.j_nominal, idx),
            k_any=np.take(self.k_any, idx),
        )

    def _take(self, idx):
        if idx is None:  # every sample: no gather
            return self.t_abs, self.k_abs, self.q_abs
        return self.t_abs[:, idx], self.k_abs[:, idx], self.q_abs[:, idx]

    def nominal_mm_s2_mm_s3(self) -> tuple[np.ndarray, np.ndarray]:
        """Path acceleration and jerk limits from the tangent alone (N,): share·min_i lim_i/|T_i|."""
        return self.a_nominal.copy(), self.j_nominal.copy()

    def accel_mm_s2(self, idx: np.ndarray | None, v_mm_s: np.ndarray, soft: bool = True) -> np.ndarray:
        """Largest |s̈| at samples ``idx`` (M,) for speeds up to ``v_mm_s`` (M,), mm/s².

        ``idx = None`` means every sample (M = N).  The path-term share of a_i over |T_i|,
        and (SOFT) the cross term of the jerk budget: 3·v·|s̈|·|K_i| <= share·j_i - v³·|Q_i|.
        """
        v = np.asarray(v_mm_s, dtype=float)
        every = slice(None) if idx is None else idx
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.adaptive:
                t, k, _ = self._take(idx)
                path = np.maximum(self.a_max_mm_s2 - v * v * k, 0.0)
                a = min3(np.where(t > 0.0, path / t, np.inf))
            else:
                a = self.a_nominal[every].copy()
            if soft:
                curved = np.flatnonzero(self.k_any[every] & (v > 0.0))
                if curved.size:
                    at = curved if idx is None else idx[curved]
                    kc, qc, vc = self.k_abs[:, at], self.q_abs[:, at], v[curved]
                    left = np.maximum(self.centripetal_share * self.j_max_mm_s3 - vc**3 * qc, 0.0)
                    cross = min3(np.where(kc > 0.0, left / (3.0 * vc * kc), np.inf))
                    a[curved] = np.minimum(a[curved], cross)
        return a

    def jerk_at_speed(self, v_mm_s: np.ndarray):
        """``a -> jerk_mm_s3(None, v, a)`` at fixed speeds v (M,): the speed terms computed once."""
        if not self.adaptive:
            return lambda a_mm_s2: self.j_nominal.copy()
        t, k, q = self.t_abs, self.k_abs, self.q_abs
        v = np.asarray(v_mm_s, dtype=float)
        v_3 = 3.0 * v
        v3_q = v**3 * q

        def jerk(a_mm_s2):
            path = np.maximum(self.j_max_mm_s3 - v_3 * np.asarray(a_mm_s2, dtype=float) * k - v3_q, 0.0)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                return np.minimum(self.max_path_jerk_mm_s3, min3(np.where(t > 0.0, path / t, np.inf)))

        return jerk

    def jerk_mm_s3(self, idx: np.ndarray | None, v_mm_s: np.ndarray, a_mm_s2: np.ndarray) -> np.ndarray:
        """Largest |s⃛| at samples ``idx`` (M,) for speeds up to v and |s̈| up to a (M,), mm/s³."""
        if not self.adaptive:
            return self.j_nominal.copy() if idx is None else self.j_nominal[idx]
        t, k, q = self._take(idx)
        v = np.asarray(v_mm_s, dtype=float)
        a = np.asarray(a_mm_s2, dtype=float)
        path = np.maximum(self.j_max_mm_s3 - 3.0 * v * a * k - v**3 * q, 0.0)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return np.minimum(self.max_path_jerk_mm_s3, min3(np.where(t > 0.0, path / t, np.inf)))


class _FixedAt:
    """``AxisBudget.at`` for the fixed split: the jerk budget does not depend on v or s̈."""

    adaptive = False

    def __init__(self, budget: AxisBudget, idx: np.ndarray):
        self.budget, self.idx = budget, idx
        self.j_nominal = np.take(budget.j_nominal, idx)

    def accel_mm_s2(self, idx: None, v_mm_s: np.ndarray, soft: bool = True) -> np.ndarray:
        return self.budget.accel_mm_s2(self.idx, v_mm_s, soft)

    def jerk_mm_s3(self, idx: None, v_mm_s: np.ndarray, a_mm_s2: np.ndarray) -> np.ndarray:
        return self.j_nominal

    def jerk_at_speed(self, v_mm_s: np.ndarray):
        return lambda a_mm_s2: self.j_nominal
