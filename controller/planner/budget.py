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

from dataclasses import dataclass, field, replace

import numpy as np

from controller.planner.types import PathSamples, PlannerLimits


def min3(x: np.ndarray) -> np.ndarray:
    """Minimum over the first axis of a (3, M) array."""
    return _reduce3(np.minimum, x)


def max3(x: np.ndarray) -> np.ndarray:
    """Maximum over the first axis of a (3, M) array."""
    return _reduce3(np.maximum, x)


def _reduce3(ufunc, x) -> np.ndarray:
    """ufunc(ufunc(x[0], x[1]), x[2]), the second step into the first one's result when it can
    hold it (the same operations, one array less)."""
    out = ufunc(x[0], x[1])
    last = x[2]
    if isinstance(out, np.ndarray) and out.shape == np.shape(last) and out.dtype == np.result_type(out, last):
        return ufunc(out, last, out=out)
    return ufunc(out, last)


def transposed(x: np.ndarray, block_rows: int = 2048) -> np.ndarray:
    """A C-contiguous copy of the transpose of a 2-D array (m, w) -> (w, m).

    Copied in blocks of ``block_rows`` rows: a plain transposing copy of a tall array writes
    each output row across the whole array (a cache miss per element); a block's source and
    target stay in cache (measured 3-4x faster on (121k, 38)).  The same values, just moved.
    """
    m = x.shape[0]
    out = np.empty((x.shape[1], m), dtype=x.dtype)
    for i in range(0, m, block_rows):
        out[:, i:i + block_rows] = x[i:i + block_rows].T
    return out


def which3(x: np.ndarray, best: np.ndarray) -> np.ndarray:
    """Axis index (0, 1, 2) where the (3, M) array ``x`` equals ``best`` (M,)."""
    first, second = x[0] == best, x[1] == best
    out = np.full(first.shape, 2, dtype=np.int8)  # np.where(first, 0, np.where(second, 1, 2))
    np.copyto(out, 1, where=second)
    np.copyto(out, 0, where=first)
    return out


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
    # what ``range_min_fixed`` derives once per path (whole-path budgets only: ``at`` gives a
    # budget of its own an empty one)
    range_cache: dict = field(default_factory=dict, repr=False)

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
            range_cache={},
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

    def range_min_fixed(self, lo: np.ndarray, hi: np.ndarray, v_mm_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lowest |s̈| and |s⃛| budget of the fixed split over each sample range [lo_k, hi_k]
        (hi_k >= lo_k) at speeds up to v_k (K,): mm/s², mm/s³.

        The same numbers as ``accel_mm_s2(idx, v)`` and ``jerk_mm_s3(idx, v, a)`` at every sample
        ``idx`` of a range (the range's v repeated), reduced by ``np.minimum`` per range, without
        gathering the samples: the tangent-only terms come from sparse tables of the whole path
        (``RangeMin``), and only the curved samples of ranges with v > 0 evaluate the cross term
        (the same expression per sample).  A minimum does not depend on the order of its
        operands, so splitting it this way gives the same values.  Whole-path budgets only
        (not one made by ``at``).
        """
        lo, hi = np.asarray(lo, dtype=np.int64), np.asarray(hi, dtype=np.int64)
        v = np.asarray(v_mm_s, dtype=float)
        cache = self.range_cache
        if not cache:
            cache["aj"] = RangeMin(self.a_nominal, self.j_nominal)
            # curved samples before each sample (N + 1,), and |K|, |Q| of the curved ones (3, C)
            cache["before"] = np.concatenate([[0], np.cumsum(self.k_any)])
            curved = np.flatnonzero(self.k_any)
            cache["k"] = np.ascontiguousarray(self.k_abs[:, curved])
            cache["q"] = np.ascontiguousarray(self.q_abs[:, curved])
        a, j = cache["aj"].query(lo, hi)
        before = cache["before"]
        c0 = before[lo]  # the curved samples in [lo, hi] are curved[c0 : c0 + cnt]
        cnt = np.where(v > 0.0, before[hi + 1] - c0, 0)
        ranges = np.flatnonzero(cnt)
        if ranges.size:
            c0, cnt = c0[ranges], cnt[ranges]
            ends = np.cumsum(cnt)
            first = ends - cnt
            pos = np.arange(int(ends[-1])) + np.repeat(c0 - first, cnt)  # positions among the curved
            kc, qc = np.take(cache["k"], pos, axis=1), np.take(cache["q"], pos, axis=1)
            vr = v[ranges]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                # accel_mm_s2's v**3 and 3·v per range, then repeated: the same numbers per sample
                left = np.maximum(self.centripetal_share * self.j_max_mm_s3 - np.repeat(vr**3, cnt) * qc, 0.0)
                cross = np.repeat(3.0 * vr, cnt) * kc  # the denominator, then the quotient in place
                np.divide(left, cross, out=cross)
                np.copyto(cross, np.inf, where=~(kc > 0.0))  # np.where(kc > 0, left / den, inf)
                cross = min3(cross)
            a[ranges] = np.minimum(a[ranges], np.minimum.reduceat(cross, first))
        return a, j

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
