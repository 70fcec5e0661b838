"""Look-ahead buffer: PathSamples -> speed cap (N,) from the blocks the controller has prepared.

While block k runs, the controller knows blocks k … k+N-1 only and assumes v = 0 at the end of
block k+N-1.  So at any s inside block k the speed may not exceed the speed from which it can
still stop at ``block_end_s[k+N-1]``:

    s in block k:   v(s) <= V_brake(block_end_s[k+N-1] - s)

    v ^        block k     k+1      k+2            (N = 2)
      |       /|        /|        /|
      |      / |       / |       / |   <- cap: braking curve to the end of block k+1,
      |     /  |      /  |      /  |      jumps up when block k+2 enters the buffer
      +----+---+-----+---+-----+---+--> s

V_brake is the exact rest-to-rest braking speed from (v, a = 0): the S-curve inverse for SOFT,
sqrt(2·a·d) for BRISK, with the lowest path acceleration and jerk of the blocks in the buffer.
When the buffer reaches the last block the program end is known and the stop at L (planned
anyway) replaces the cap.  A sample on a block boundary belongs to the block that ends there.
With short blocks and small N this cap is what makes the feed saw-tooth.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import minimum_filter1d

from controller.planner.scurve import scurve_reachable_speed_mm_s, trapezoid_reachable_speed_mm_s
from controller.planner.types import Profile


def _window_min(values: np.ndarray, n: int) -> np.ndarray:
    """out[k] = min(values[k : k+n]) (window clipped at the end)."""
    size = min(n, values.size)
    if size <= 1:
        return values.copy()
    # minimum_filter1d centres the window at k - origin: shift it to start at k.
    padded = np.concatenate([values, np.full(size, values[-1])])
    out = minimum_filter1d(padded, size=size, mode="nearest", origin=-(size // 2))
    return out[: values.size]


def lookahead_cap(samples, a_path_mm_s2: np.ndarray, j_path_mm_s3: np.ndarray, n_blocks: int,
                  profile) -> np.ndarray:
    """Speed cap (N,) in mm/s from the look-ahead buffer (inf where the buffer sees the end).

    Parameters
    ----------
    samples : PathSamples
        The path samples (uses ``s_mm`` and ``block_end_s_mm``).
    a_path_mm_s2, j_path_mm_s3 : ndarray, shape (N,)
        Path acceleration and jerk limits at the samples.
    n_blocks : int
        Look-ahead buffer size N in blocks.
    profile : Profile
        SOFT: jerk-limited braking; BRISK: acceleration-limited braking.
    """
    ends = samples.block_end_s_mm
    n_b = ends.size
    s = samples.s_mm
    # block k owns (end of k-1, end of k]; bincount counts repeated indices like np.add.at
    first_after = np.bincount(samples.block_end_index[:-1] + 1, minlength=s.size)
    block = np.minimum(np.cumsum(first_after), n_b - 1)
    horizon = block + n_blocks - 1
    capped = horizon < n_b - 1
    cap = np.full(s.size, np.inf)
    if not np.any(capped):
        return cap
    starts = np.searchsorted(block, np.arange(n_b), side="left")
    starts = np.minimum(starts, s.size - 1)
    a_block = _window_min(np.minimum.reduceat(a_path_mm_s2, starts), n_blocks)
    j_block = _window_min(np.minimum.reduceat(j_path_mm_s3, starts), n_blocks)
    b = block[capped]
    d = ends[horizon[capped]] - s[capped]
    if profile is Profile.BRISK:
        cap[capped] = trapezoid_reachable_speed_mm_s(0.0, d, a_block[b])
    else:
        cap[capped] = scurve_reachable_speed_mm_s(0.0, d, a_block[b], j_block[b])
    return cap
