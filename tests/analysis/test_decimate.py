"""Min/max decimation keeps every bin's extrema, in order; short arrays are kept whole."""

import numpy as np

from controller.analysis.decimate import column_envelope, column_mode, decimate_minmax, minmax_indices


def test_minmax_indices_keep_every_bin_extremum():
    rng = np.random.default_rng(0)
    y = rng.normal(size=1_000_003)
    y[123_457] = 50.0  # a one-sample spike
    y[999_999] = -50.0
    idx = minmax_indices(y, 1000)
    assert idx.size <= 2 * 1000 + 2
    assert np.all(np.diff(idx) > 0)
    assert {0, y.size - 1, 123_457, 999_999} <= set(idx.tolist())
    size = -(-y.size // 1000)
    for b in (0, 7, 999):  # spot checks: each bin's min and max are kept
        chunk = slice(b * size, min((b + 1) * size, y.size))
        assert b * size + int(np.argmax(y[chunk])) in idx
        assert b * size + int(np.argmin(y[chunk])) in idx
    x, yy = decimate_minmax(np.arange(y.size), y, 1000)
    assert yy.max() == 50.0 and yy.min() == -50.0 and x.size == idx.size


def test_small_arrays_are_not_decimated():
    np.testing.assert_array_equal(minmax_indices(np.arange(10.0), 100), np.arange(10))


def test_column_envelope_matches_a_loop_over_columns():
    rng = np.random.default_rng(1)
    x = np.sort(rng.uniform(0.0, 10.0, 5000))
    y = np.sin(x * 7.0) + rng.normal(scale=0.1, size=x.size)
    y[1234] = 9.0  # a one-sample spike stays the column's maximum
    centre, lo, hi, mean = column_envelope(x, y, 37, (0.0, 10.0))
    edges = np.linspace(0.0, 10.0, 38)
    np.testing.assert_allclose(centre, 0.5 * (edges[1:] + edges[:-1]))
    for c in range(37):  # the independent method: a mask per column
        m = (x >= edges[c]) & ((x < edges[c + 1]) | (c == 36))
        assert lo[c] == y[m].min() and hi[c] == y[m].max()
        np.testing.assert_allclose(mean[c], y[m].mean(), rtol=1e-12)
    assert np.nanmax(hi) == 9.0


def test_column_envelope_empty_columns_are_nan():
    centre, lo, hi, mean = column_envelope(np.array([0.0, 0.1, 9.9]), np.array([1.0, 2.0, 3.0]), 10, (0.0, 10.0))
    assert np.isnan(lo[1:9]).all() and np.isnan(hi[1:9]).all() and np.isnan(mean[1:9]).all()
    assert (lo[0], hi[0], mean[0]) == (1.0, 2.0, 1.5) and hi[9] == 3.0


def test_column_mode_is_the_most_frequent_code():
    x = np.array([0.1, 0.2, 0.3, 1.5, 1.6, 3.5])
    code = np.array([2, 2, 5, 0, 4, 1])
    np.testing.assert_array_equal(column_mode(x, code, 4, (0.0, 4.0)), [2, 0, -1, 1])  # tie 0/4 -> 0
