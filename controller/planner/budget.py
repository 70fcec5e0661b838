"""Axis budgets along the path: the per-sample path limits and the exact axis check.

With T, K, Q the first three s-derivatives of r(s), the axis kinematics along the path are

    v_i = v·T_i,   a_i = s̈·T_i + v²·K_i,   j_i = s⃛·T_i + 3·v·s̈·K_i + v³·Q_i.

* :class:`PathBudget` holds the 1-D limits the SOFT and BRISK planners plan with, |s̈| <= A(s)
  and |s⃛| <= J(s) per sample, and answers "the lowest budget over a range of samples" (the
  phases of a piece) by a sparse table (:class:`RangeMin`).  The exact mode lowers A and J
  at samples where a plan broke an axis limit (``lower``).
* :class:`AxisGeometry` holds T, K, Q per axis and evaluates the exact sums above for a
  plan's (v, s̈, s⃛) at samples (``use``), as ratios to the axis limits.

Arrays are stored axis-major, shape (3, N): reductions over the three axes are then three
contiguous element-wise operations instead of a slow short-axis reduction.
"""

from __future__ import annotations

import numpy as np

from controller.planner.types import PathSamples, PlannerLimits


def min3(x: np.ndarray) -> np.ndarray:
    """Minimum over the first axis of a (3, M) array."""
    return np.minimum(np.minimum(x[0], x[1]), x[2])


def max3(x: np.ndarray) -> np.ndarray:
    """Maximum over the first axis of a (3, M) array."""
    return np.maximum(np.maximum(x[0], x[1]), x[2])


def transposed(x: np.ndarray, block_rows: int = 2048) -> np.ndarray:
    """A C-contiguous copy of the transpose of a 2-D array (m, w) -> (w, m).

    Copied in blocks of ``block_rows`` rows: a plain transposing copy of a tall array writes
    each output row across the whole array (a cache miss per element); a block's source and
    target stay in cache.  The same values, just moved.
    """
    m = x.shape[0]
    out = np.empty((x.shape[1], m), dtype=x.dtype)
    for i in range(0, m, block_rows):
        out[:, i:i + block_rows] = x[i:i + block_rows].T
    return out


def which3(x: np.ndarray, best: np.ndarray) -> np.ndarray:
    """Axis index (0, 1, 2) where the (3, M) array ``x`` equals ``best`` (M,) (the first one)."""
    out = np.full(best.shape, 2, dtype=np.int8)
    np.copyto(out, 1, where=x[1] == best)
    np.copyto(out, 0, where=x[0] == best)
    return out


class AxisGeometry:
    """T, K, Q of the samples per axis (each (3, N), signed and absolute) and the axis limits.

    ``curved`` (N,) marks the samples with curvature (any K_i != 0; NaN counts as curved):
    only there can the curvature terms add to an axis' acceleration or jerk.
    """

    def __init__(self, tangent: np.ndarray, curvature: np.ndarray, dcurvature: np.ndarray,
                 limits: PlannerLimits):
        self.t = np.ascontiguousarray(np.asarray(tangent, dtype=float).T)
        self.k = np.ascontiguousarray(np.asarray(curvature, dtype=float).T)
        self.q = np.ascontiguousarray(np.asarray(dcurvature, dtype=float).T)
        self.t_abs, self.k_abs, self.q_abs = np.abs(self.t), np.abs(self.k), np.abs(self.q)
        self.a_max_mm_s2 = np.asarray(limits.a_max_mm_s2, dtype=float)[:, None]
        self.j_max_mm_s3 = np.asarray(limits.j_max_mm_s3, dtype=float)[:, None]
        self.curved = ~(max3(self.k_abs) == 0.0)

    @classmethod
    def from_samples(cls, samples: PathSamples, limits: PlannerLimits) -> "AxisGeometry":
        return cls(samples.tangent, samples.curvature, samples.dcurvature, limits)

    def tangent_limits(self, limits: PlannerLimits) -> tuple[np.ndarray, np.ndarray]:
        """Path limits from the tangent alone (N,): min_i a_i/|T_i| mm/s² and
        min(MAX_PATH_JERK, min_i j_i/|T_i|) mm/s³ (the whole axis limits, no curvature)."""
        with np.errstate(divide="ignore"):
            a = 1.0 / max3(self.t_abs / self.a_max_mm_s2)
            j = np.minimum(float(limits.max_path_jerk_mm_s3), 1.0 / max3(self.t_abs / self.j_max_mm_s3))
        return a, j

    def between(self, lo: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """T, K, Q (each (3, M)) at the fractions ``w`` (M,) of the intervals [lo, lo + 1] (M,),
        linear between the samples."""
        w = np.asarray(w, dtype=float)
        return tuple(x[:, lo] + w * (x[:, lo + 1] - x[:, lo]) for x in (self.t, self.k, self.q))

    def use(self, idx: np.ndarray, v_mm_s: np.ndarray, a_mm_s2: np.ndarray, j_mm_s3: np.ndarray,
            tkq: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None):
        """Exact axis use of the motion (v, s̈, s⃛) (M,) at samples ``idx`` (M,) (or with the
        geometry ``tkq`` = (T, K, Q), each (3, M), of points between samples).

        Returns (accel ratio, accel axis, jerk ratio, jerk axis), each (M,): the largest
        |s̈·T_i + v²·K_i|/a_i and |s⃛·T_i + 3·v·s̈·K_i + v³·Q_i|/j_i over the axes, and which axis.
        """
        t, k, q = (self.t[:, idx], self.k[:, idx], self.q[:, idx]) if tkq is None else tkq
        v, a, j = (np.asarray(x, dtype=float) for x in (v_mm_s, a_mm_s2, j_mm_s3))
        acc = np.abs(a * t + v * v * k) / self.a_max_mm_s2
        jerk = np.abs(j * t + 3.0 * v * a * k + v ** 3 * q) / self.j_max_mm_s3
        r_a, r_j = max3(acc), max3(jerk)
        return r_a, which3(acc, r_a), r_j, which3(jerk, r_j)


class PathBudget:
    """The 1-D path limits per sample, |s̈| <= ``a_mm_s2`` (N,) and |s⃛| <= ``j_mm_s3`` (N,),
    with their minima over sample ranges (``range_min``).  ``lower`` tightens them at some
    samples (the exact mode's axis check); the range table is rebuilt on the next query."""

    def __init__(self, a_mm_s2: np.ndarray, j_mm_s3: np.ndarray):
        self.a_mm_s2 = np.array(a_mm_s2, dtype=float)
        self.j_mm_s3 = np.array(j_mm_s3, dtype=float)
        self._table: RangeMin | None = None

    def lower(self, idx: np.ndarray, a_mm_s2: np.ndarray, j_mm_s3: np.ndarray) -> None:
        """Lower the budgets at samples ``idx`` to at most ``a_mm_s2``, ``j_mm_s3`` (M,)."""
        np.minimum.at(self.a_mm_s2, idx, a_mm_s2)
        np.minimum.at(self.j_mm_s3, idx, j_mm_s3)
        self._table = None

    def range_min(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lowest |s̈| and |s⃛| budget over each sample range [lo_k, hi_k] (K,), mm/s², mm/s³."""
        if self._table is None:
            self._table = RangeMin(self.a_mm_s2, self.j_mm_s3)
        a, j = self._table.query(np.asarray(lo, dtype=np.int64), np.asarray(hi, dtype=np.int64))
        return a, j


class RangeMin:
    """Minimum of fixed arrays x_c (N,) over index ranges, by a sparse table.

    Level k holds the minimum of every window of 2^k samples, so a range of L <= 2^LEVELS - 1
    samples is the minimum of two overlapping windows (two lookups, no reduction); longer ranges
    (rare: the phases of a piece span a few samples) are reduced with ``np.minimum.reduceat``.
    The minimum is exact, so any split of a range gives the same value as reducing it whole.
    The arrays share the table ((LEVELS·N, C), a sample's C values side by side): one gather
    per lookup serves all of them.
    """

    LEVELS = 4  # windows of 1, 2, 4, 8 samples: ranges of up to 15 samples in two lookups
    _LOG2 = np.array([0, 0, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 3, 3, 3, 3], dtype=np.int64)  # floor(log2 L)

    def __init__(self, *xs: np.ndarray):
        self.xs = [np.asarray(x, dtype=float) for x in xs]
        n = self.xs[0].size
        table = np.full((self.LEVELS, n, len(xs)), np.inf)  # windows running past the end: never looked up
        table[0] = np.stack(self.xs, axis=1)
        for k in range(1, self.LEVELS):
            h = 1 << (k - 1)
            if h < n:
                np.minimum(table[k - 1, :n - h], table[k - 1, h:], out=table[k, :n - h])
        self.table, self.n = table.reshape(self.LEVELS * n, len(xs)), n

    def query(self, lo: np.ndarray, hi: np.ndarray) -> list[np.ndarray]:
        """[min x_c[lo_k .. hi_k] per range (K,) for each array], for 0 <= lo_k <= hi_k < N."""
        span = hi - lo + 1
        top = (1 << self.LEVELS) - 1
        k = self._LOG2[np.minimum(span, top)]
        base = k * self.n
        both = np.minimum(np.take(self.table, base + lo, axis=0), np.take(self.table, base + hi + 1 - (1 << k), axis=0))
        out = [np.ascontiguousarray(both[:, c]) for c in range(len(self.xs))]
        long = np.flatnonzero(span > top)
        if long.size:
            for o, x in zip(out, self.xs):
                o[long] = _range_min(x, lo[long], hi[long])
        return out


def _range_min(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Minimum of x (N,) over each inclusive index range [lo_k, hi_k] (hi_k >= lo_k, any order)."""
    idx = np.empty(2 * lo.size, dtype=np.int64)
    idx[0::2], idx[1::2] = lo, hi + 1
    # reduceat needs every index inside the array, and reduces the last one to the array's end:
    # end the array just after the highest range (a view) or, at the path's end, one inf later
    top = int(np.max(hi)) + 1
    x = x[:top + 1] if top < x.size else np.append(x, np.inf)
    return np.minimum.reduceat(x, idx)[0::2]


