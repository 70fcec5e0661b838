"""Min/max decimation of long sample arrays (10⁶–10⁷ IPO cycles) that keeps every extremum.

The samples are cut into equal-count bins and the minimum and maximum of each bin are kept, in
their original order, so a one-cycle spike survives the decimation.  Used for the figures
(:mod:`controller.analysis.plots`) and for the small run digests of a comparison
(:mod:`controller.study.comparison`); no plotting here.
"""

from __future__ import annotations

import numpy as np

DEFAULT_BINS = 2000


def minmax_indices(y: np.ndarray, n_bins: int = DEFAULT_BINS) -> np.ndarray:
    """Indices of the min and max of ``y`` in each of ``n_bins`` equal-count bins, sorted.

    Parameters
    ----------
    y : ndarray, shape (N,)
        Values (NaN-free).
    n_bins : int
        Number of bins; at most ``2 n_bins + 2`` indices are returned (first and last included).

    Returns
    -------
    ndarray of int
        Sorted unique indices into y; all of them if N <= 2 n_bins.
    """
    y = np.asarray(y, dtype=float)
    n = y.size
    if n <= 2 * n_bins + 2:
        return np.arange(n)
    size = -(-n // n_bins)
    padded = np.concatenate([y, np.full(size * n_bins - n, y[-1])]).reshape(n_bins, size)
    base = np.arange(n_bins) * size
    idx = np.concatenate([[0, n - 1], base + np.argmin(padded, axis=1), base + np.argmax(padded, axis=1)])
    return np.unique(np.minimum(idx, n - 1))


def decimate_minmax(x: np.ndarray, y: np.ndarray, n_bins: int = DEFAULT_BINS) -> tuple[np.ndarray, np.ndarray]:
    """``(x[idx], y[idx])``, (M,) each, with the indices of :func:`minmax_indices` on y (N,): at most
    2·``n_bins`` samples in their original order, every bin's minimum and maximum of y kept."""
    idx = minmax_indices(y, n_bins)
    return np.asarray(x)[idx], np.asarray(y)[idx]


def column_envelope(x: np.ndarray, y: np.ndarray, n_columns: int,
                    x_range: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Min, max and mean of ``y`` in ``n_columns`` equal-width columns of ``x`` (one per pixel
    column of a figure): what a long run's curve looks like when it has more samples than pixels.

    Parameters
    ----------
    x : ndarray, shape (N,)
        Abscissa (e.g. the path position s, mm), any order.
    y : ndarray, shape (N,)
        Values (NaN-free).
    n_columns : int
        Number of columns over ``x_range`` (>= 1).
    x_range : (float, float), optional
        Columns span ``[lo, hi]``; default the range of x.

    Returns
    -------
    centre, y_min, y_max, y_mean : ndarray, shape (n_columns,) each
        Column centres (x units) and the minimum, maximum and mean of the samples in each column;
        NaN where a column holds no sample.  For samples equally spaced in time (one per IPO
        cycle) the mean is the time-weighted mean over the column.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n_columns = max(int(n_columns), 1)
    lo, hi = (float(x.min()), float(x.max())) if x_range is None else map(float, x_range)
    width = (hi - lo) / n_columns if hi > lo else 1.0
    col = np.clip(((x - lo) / width).astype(np.int64), 0, n_columns - 1) if x.size else np.zeros(0, np.int64)
    count = np.bincount(col, minlength=n_columns)
    y_min = np.full(n_columns, np.inf)
    y_max = np.full(n_columns, -np.inf)
    np.minimum.at(y_min, col, y)
    np.maximum.at(y_max, col, y)
    total = np.bincount(col, weights=y, minlength=n_columns)
    empty = count == 0
    with np.errstate(invalid="ignore", divide="ignore"):
        y_mean = total / count
    y_min[empty] = y_max[empty] = y_mean[empty] = np.nan
    centre = lo + (np.arange(n_columns) + 0.5) * width
    return centre, y_min, y_max, y_mean


def column_mode(x: np.ndarray, code: np.ndarray, n_columns: int,
                x_range: tuple[float, float] | None = None) -> np.ndarray:
    """The most frequent non-negative integer ``code`` (N,) in each of the columns of
    :func:`column_envelope` (same x, n_columns, x_range), shape (n_columns,); -1 where a column
    is empty.  Ties go to the smaller code.  For one sample per IPO cycle: the code that holds
    the longest time in the column (e.g. the binding limit)."""
    x = np.asarray(x, dtype=float)
    code = np.asarray(code, dtype=np.int64)
    n_columns = max(int(n_columns), 1)
    if x.size == 0:
        return np.full(n_columns, -1, dtype=np.int64)
    lo, hi = (float(x.min()), float(x.max())) if x_range is None else map(float, x_range)
    width = (hi - lo) / n_columns if hi > lo else 1.0
    col = np.clip(((x - lo) / width).astype(np.int64), 0, n_columns - 1)
    k = int(code.max()) + 1
    counts = np.bincount(col * k + code, minlength=n_columns * k).reshape(n_columns, k)
    out = np.argmax(counts, axis=1).astype(np.int64)
    out[counts.sum(axis=1) == 0] = -1
    return out
