"""Small performance helpers shared by the stages."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np


@contextmanager
def paused_gc() -> Iterator[None]:
    """Pause Python's cyclic garbage collector for a bulk build of acyclic objects.

    The reader and the path builder make one small object per NC block; the collector would
    rescan all of them again and again as they pile up (measured on stellabee1, 169k blocks:
    reading 1.25 s -> 0.79 s, path building 1.57 s -> 0.90 s).  Reference counting still frees
    everything; the collector is restored (and not forced) afterwards.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def searchsorted_sorted(a: np.ndarray, v: np.ndarray, side: str = "left") -> np.ndarray:
    """``np.searchsorted(a, v, side)`` for a non-decreasing 1-D ``v`` (same result).

    Only the part of ``a`` between ``v[0]`` and ``v[-1]`` is searched; when it is much shorter
    than ``v``, each of its entries is found among the points instead and the counts are
    repeated (O(len(v)), no per-point search: the IPO set-points of a chunk against a table
    of piece or element starts).
    """
    v = np.asarray(v)
    if v.ndim != 1 or v.size < 2:
        return np.searchsorted(a, v, side=side)
    lo = int(np.searchsorted(a, v[0], side=side))
    hi = int(np.searchsorted(a, v[-1], side=side))
    if 8 * (hi - lo) > v.size:
        return np.searchsorted(a[lo:hi], v, side=side) + lo
    # a[j] is counted from the first point that passes it (a[j] <= v for "right", < for "left")
    first = np.searchsorted(v, a[lo:hi], side="left" if side == "right" else "right")
    counts = np.diff(np.concatenate([[0], first, [v.size]]))
    return np.repeat(np.arange(lo, hi + 1, dtype=np.intp), counts)
