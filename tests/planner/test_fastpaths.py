"""Planner helpers against the plain numpy expressions they stand for (sparse-table range minima,
blocked transposes, searches, the three-axis reductions, erosion, the rest-to-rest reachable speed)."""


import numpy as np
import pytest

import controller.planner.pieces as pieces

from controller.planner.budget import RangeMin, transposed

def _random_ranges(rng, n, k, long_share=0.1):
    """k ranges [lo, hi] in [0, n): mostly short, some long, some at both ends of the array."""
    span = np.where(rng.random(k) < long_share, rng.integers(16, 16 + n, k), rng.integers(1, 16, k))
    lo = rng.integers(0, n, k)
    lo[:3] = [0, n - 1, max(n - 5, 0)]
    hi = np.minimum(lo + span - 1, n - 1)
    return lo, hi


@pytest.mark.parametrize("n", [1, 2, 7, 8, 9, 1000])
def test_range_min_matches_reduce(n):
    rng = np.random.default_rng(n)
    x = rng.random(n)
    x[rng.random(n) < 0.1] = np.inf
    lo, hi = _random_ranges(rng, n, 500)
    (got,) = RangeMin(x).query(lo, hi)
    want = np.array([np.min(x[a:b + 1]) for a, b in zip(lo, hi)])
    assert np.array_equal(got, want)
    got_x, got_y = RangeMin(x, -x).query(lo, hi)  # two arrays in one table
    assert np.array_equal(got_x, want)
    assert np.array_equal(got_y, [np.min(-x[a:b + 1]) for a, b in zip(lo, hi)])


def test_range_min_propagates_nan():
    x = np.arange(40.0)
    x[20] = np.nan
    lo, hi = np.array([0, 19, 21, 0, 20]), np.array([19, 20, 39, 39, 20])
    (got,) = RangeMin(x).query(lo, hi)
    assert np.array_equal(got[[0, 2]], [0.0, 21.0]) and np.all(np.isnan(got[[1, 3, 4]]))


@pytest.mark.parametrize("shape", [(0, 38), (1, 38), (2047, 5), (2048, 38), (5000, 38), (7, 3)])
def test_transposed_is_the_contiguous_transpose(shape):
    x = np.random.default_rng(0).random(shape)
    got = transposed(x)
    assert got.flags["C_CONTIGUOUS"] and np.array_equal(got, x.T)
    assert np.array_equal(transposed(x, block_rows=3), x.T)


def test_search_right_reuses_equal_bounds():
    """``_search_right`` = ``np.searchsorted(side="right")``, also with repeated and NaN bounds."""
    rng = np.random.default_rng(3)
    s = np.cumsum(rng.random(500) + 0.01)
    bounds = np.sort(rng.choice(s, (7, 60)) + rng.choice([0.0, 0.005], (7, 60)), axis=0)
    bounds[2] = bounds[1]  # zero-duration phases end where the previous one does
    bounds[5, ::3] = bounds[4, ::3]
    bounds[6, 7] = np.nan
    before = bounds[0] - rng.choice([0.0, 0.5], 60)
    before[::2] = bounds[0, ::2]
    got = pieces._search_right(s, bounds, before, np.searchsorted(s, before, side="right"))
    assert np.array_equal(got, np.searchsorted(s, bounds.ravel(), side="right").reshape(bounds.shape))


def test_round_tables_assemble_the_rows_each_round_wrote():
    from controller.planner.pieces import PieceTable
    from controller.planner.soft import _RoundTables

    tables = _RoundTables()
    first = PieceTable(4, np.arange(4 * 38, dtype=float).reshape(4, 38))
    tables.advance(4, None, np.arange(4), first)
    second = PieceTable(2, -np.arange(2 * 38, dtype=float).reshape(2, 38) - 1.0)
    # the next chain: pieces 0, 1 and 3 of the first, two fresh ones between
    src, fresh = np.array([0, 1, 0, 0, 3]), np.array([2, 3])
    tables.advance(5, src, fresh, second)
    got = tables.assemble().buf
    assert tables.size == 5
    assert np.array_equal(got, np.stack([first.buf[0], first.buf[1], second.buf[0], second.buf[1], first.buf[3]]))


def test_reachable_speed_from_rest_is_the_general_form():
    """The look-ahead's braking-to-rest speeds (v_end = 0) without the v_end terms: bitwise."""
    from controller.planner import scurve

    rng = np.random.default_rng(4)
    n = 20000
    d = np.exp(rng.normal(size=n) * 3.0)
    d[:50] = 0.0
    a = np.exp(rng.normal(size=n) * 2.0) * 1000.0
    j = np.exp(rng.normal(size=n) * 2.0) * 40000.0
    short = d <= (a * a / j) * (a / j)
    for v_end in (0.0, -0.0):
        want = scurve._reachable_split(np.asarray(v_end), d, a, j, short)
        assert np.array_equal(scurve._reachable_from_rest(d, a, j, short), want)
        assert np.array_equal(scurve.scurve_reachable_speed_mm_s(v_end, d, a, j), want)
    assert short.any() and (~short).any()


def test_last_max_per_run_is_the_stable_sort_pick():
    from controller.planner.soft import _last_max_per_run

    rng = np.random.default_rng(5)
    owner = np.sort(rng.integers(0, 300, 3000))
    ratio = rng.choice([-np.inf, 0.5, 1.0, 2.0], owner.size) * rng.choice([1.0, 1.0, 3.0], owner.size)
    order = np.lexsort((ratio, owner))
    last = np.flatnonzero(np.diff(np.concatenate([owner[order], [-1]])) != 0)
    assert np.array_equal(_last_max_per_run(owner, ratio), order[last])
    assert np.array_equal(_last_max_per_run(np.zeros(1, dtype=np.int64), np.array([-np.inf])), [0])


def test_three_axis_helpers_are_the_plain_expressions():
    from controller.planner.budget import max3, min3, which3

    rng = np.random.default_rng(7)
    x = rng.choice([0.0, 1.0, 2.0, np.inf, np.nan], (3, 500))
    assert np.array_equal(min3(x), np.minimum(np.minimum(x[0], x[1]), x[2]), equal_nan=True)
    assert np.array_equal(max3(x), np.maximum(np.maximum(x[0], x[1]), x[2]), equal_nan=True)
    best = max3(x)
    want = np.where(x[0] == best, 0, np.where(x[1] == best, 1, 2)).astype(np.int8)
    got = which3(x, best)
    assert got.dtype == np.int8 and np.array_equal(got, want)
    assert np.array_equal(max3(np.ones((3, 1)) * [[1.0], [3.0], [2.0]]), [3.0])  # (3, 1) columns
    assert np.array_equal(min3(x[:, :1] * np.ones((3, 4))), np.minimum(np.minimum(x[0, :1], x[1, :1]), x[2, :1]) * np.ones(4), equal_nan=True)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 500])
def test_erode_is_the_index_form(n):
    from controller.planner.velocity_limit import _erode

    rng = np.random.default_rng(n)
    v = rng.choice([1.0, 2.0, 3.0, np.inf, np.nan], n)
    reason, axis = rng.integers(0, 9, n).astype(np.int8), rng.integers(-1, 3, n).astype(np.int8)
    idx = np.arange(n)
    best = idx.copy()
    for shift in (-1, 1):
        other = np.clip(idx + shift, 0, max(n - 1, 0))
        best = np.where(v[other] < v[best], other, best)
    for got, want in zip(_erode(v, reason, axis), (v[best], reason[best], axis[best])):
        assert got.dtype == want.dtype and np.array_equal(got, want, equal_nan=True)
