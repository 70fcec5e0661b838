"""Windowed search: the nearest segment among those near a given curve parameter.

With ``s_hint_mm`` and ``window_mm`` only the segments whose parameter range meets
[s_hint − w, s_hint + w] are candidates.  This is the "same place on the path" distance, e.g.
the actual tool point against the commanded path near the commanded s, which cannot jump to
another pass of a raster that happens to be closer.  It is exact within the window, and the
brute force's answer (ties to the lowest segment index): branch and bound over runs of
``BLOCK`` consecutive segments, the run holding s_hint first, then one union box for the runs of
the window on each side of it (a sparse table of boxes over ranges of runs), and only where that
box comes within the best distance the runs of that side whose own bounding box does.
"""

from __future__ import annotations

import numpy as np

from controller.nearest.curve import Curve
from controller.nearest.segments import CACHE_PAIRS, ROUND_MM, project_on_segments, segment_table

# consecutive segments per bounding box (8: few projections for the run holding the hint; the
# union boxes keep the tests of the other runs few)
BLOCK = 8


def block_boxes(curve: Curve) -> np.ndarray:
    """Bounding boxes (6, B) mm of the runs of ``BLOCK`` consecutive segments: lo xyz, hi xyz."""
    pos = curve.pos_mm
    n_seg = curve.n_segments
    starts = np.arange(0, n_seg, BLOCK)
    ends = np.minimum(starts + BLOCK, n_seg)  # the last vertex of each block
    lo = np.minimum(np.minimum.reduceat(pos[:-1], starts, axis=0), pos[ends])
    hi = np.maximum(np.maximum.reduceat(pos[:-1], starts, axis=0), pos[ends])
    return np.ascontiguousarray(np.column_stack([lo, hi]).T)


def range_boxes(boxes: np.ndarray, longest: int) -> np.ndarray:
    """Union boxes of ranges of runs (a sparse table), (6, L · B) mm: lo xyz, hi xyz; column
    k · B + b is the union of the boxes of runs b .. b + 2^k − 1 (fewer at the end), for ranges
    of up to ``longest`` runs."""
    levels = [boxes]
    width = 1
    while 2 * width <= longest:
        prev = levels[-1]
        union = prev.copy()
        np.minimum(prev[0:3, :-width], prev[0:3, width:], out=union[0:3, :-width])
        np.maximum(prev[3:6, :-width], prev[3:6, width:], out=union[3:6, :-width])
        levels.append(union)
        width *= 2
    return np.concatenate(levels, axis=1)


def range_box_distance(p: np.ndarray, levels: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                       n_runs: int) -> np.ndarray:
    """Distance (C,) mm of points p (C, 3) to the union box of runs lo .. hi (C,) (lo <= hi), a
    lower bound of the distance to every segment of those runs: the union of the two
    (overlapping) power-of-two ranges of ``levels`` (:func:`range_boxes` of ``n_runs`` runs)
    covering lo .. hi."""
    count = hi - lo + 1
    k = np.zeros_like(count)  # floor(log2(count)), by integer steps (a few: the windows are short)
    while True:
        more = count >= np.left_shift(2, k)
        if not more.any():
            break
        k += more
    first = k * n_runs + lo
    second = first + (count - np.left_shift(1, k))
    total = None
    for c in range(3):  # column by column: 1-D gathers and arithmetic, as _box_distance
        x = p[:, c]
        low = np.minimum(np.take(levels[c], first), np.take(levels[c], second))
        high = np.maximum(np.take(levels[c + 3], first), np.take(levels[c + 3], second))
        gap = np.maximum(low - x, x - high)
        np.maximum(gap, 0.0, out=gap)
        gap *= gap
        total = gap if total is None else total + gap
    return np.sqrt(total, out=total)


def _box_distance(p: np.ndarray, boxes: np.ndarray, block: np.ndarray) -> np.ndarray:
    """Distance of points p (C, 3) to the boxes ``block`` (C, w), a lower bound of the distance
    to every segment of the block."""
    total = None
    for c in range(3):
        x = p[:, c, None]
        gap = np.maximum(np.take(boxes[c], block) - x, x - np.take(boxes[c + 3], block))
        np.maximum(gap, 0.0, out=gap)
        gap *= gap
        total = gap if total is None else total + gap
    return np.sqrt(total, out=total)


def window_search(curve: Curve, p: np.ndarray, s_hint: np.ndarray, window_mm: float | np.ndarray,
                  budget: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact nearest segment (N,) and its u (N,) for points p (N, 3) mm among the segments whose
    s range meets [s_hint − w, s_hint + w] (s_hint (N,) mm, w = ``window_mm``: one half-width
    for all points or one per point (N,), mm).

    Branch and bound on runs of ``BLOCK`` segments: the run holding s_hint is measured first;
    the other runs of the window are measured only where their bounding box comes within the
    best distance (+ rounding slack), and are tested only on the sides of the home run whose
    union box (:func:`range_boxes`) does.  The answer is the brute force's over the window, ties
    included (the lowest segment index among equal distances).
    """
    s = curve.s_mm
    n_seg = curve.n_segments
    first = np.clip(np.searchsorted(s[1:], s_hint - window_mm, side="left"), 0, n_seg - 1)
    last = np.clip(np.searchsorted(s[:-1], s_hint + window_mm, side="right") - 1, 0, n_seg - 1)
    last = np.maximum(last, first)
    centre = np.clip(np.searchsorted(s, s_hint, side="right") - 1, first, last)
    table = segment_table(curve)
    boxes = block_boxes(curve)
    offsets = np.arange(BLOCK)

    def measure(ids: np.ndarray, block: np.ndarray):
        """Best (dist², segment, u) of points ids over block (len(ids),) within their windows."""
        seg = block[:, None] * BLOCK + offsets
        valid = (seg >= first[ids, None]) & (seg <= last[ids, None])
        seg = np.minimum(seg, n_seg - 1)
        dist2, u = project_on_segments(np.take(p, ids, axis=0), table, seg)
        dist2[~valid] = np.inf
        j = np.argmin(dist2, axis=1)  # the lowest index among ties
        rows = np.arange(len(ids))
        return dist2[rows, j], seg[rows, j], u[rows, j]

    # 1. the run holding the hint; then, for each side of it, one box: the union of the boxes of
    # the window's runs on that side (where it is farther than the best distance, no segment on
    # that side can do better: the usual case, 2 box tests instead of ~8).  Chunk by chunk, so the
    # temporaries stay in cache
    b_first, b_last = first // BLOCK, last // BLOCK
    n_runs = boxes.shape[1]
    levels = range_boxes(boxes, int(np.max(b_last - b_first, initial=0)))
    best_d2 = np.empty(len(p))
    best_seg = np.zeros(len(p), np.int64)
    best_u = np.zeros(len(p))
    left = np.zeros(len(p), bool)  # the runs before the home run must be tested one by one
    right = np.zeros(len(p), bool)  # ... and those after it
    home = centre // BLOCK
    chunk = max(1, CACHE_PAIRS // BLOCK)
    for lo in range(0, len(p), chunk):
        sl = slice(lo, min(lo + chunk, len(p)))
        d2, best_seg[sl], best_u[sl] = measure(np.arange(sl.start, sl.stop), home[sl])
        best_d2[sl] = d2
        reach = np.sqrt(d2) + ROUND_MM
        h, bf, bl, q = home[sl], b_first[sl], b_last[sl], p[sl]
        # a point without runs on a side is given a valid one-run range there, and masked out
        left[sl] = (h > bf) & (range_box_distance(q, levels, bf, np.maximum(h - 1, bf), n_runs) <= reach)
        right[sl] = (h < bl) & (range_box_distance(q, levels, np.minimum(h + 1, bl), bl, n_runs) <= reach)
    best = np.sqrt(best_d2)
    # 2. the runs of the sides whose union box is near, by their own boxes
    b_first = np.where(left, b_first, home)
    b_last = np.where(right, b_last, home)
    # points sorted by their number of runs
    count = b_last - b_first + 1
    order = np.argsort(count, kind="stable")
    order = order[count[order] > 1]
    count_sorted = count[order]
    pair_point, pair_block = [], []
    lo = 0
    cap = min(budget, 4 * CACHE_PAIRS)
    while lo < order.size:
        # pairs of the first m points: m × count (non-decreasing), so at most cap // count[lo] + 1
        # of them need looking at
        m = min(order.size - lo, cap // int(count_sorted[lo]) + 1)
        sizes = np.arange(1, m + 1) * count_sorted[lo:lo + m]
        hi = lo + max(1, int(np.searchsorted(sizes, cap, side="right")))
        ids = order[lo:hi]
        block = b_first[ids, None] + np.arange(int(count_sorted[hi - 1]))
        candidate = block <= b_last[ids, None]
        block = np.minimum(block, b_last[ids, None])
        near = _box_distance(np.take(p, ids, axis=0), boxes, block) <= best[ids, None] + ROUND_MM
        candidate &= near & (block != home[ids, None])
        r, c = np.nonzero(candidate)
        pair_point.append(ids[r])
        pair_block.append(block[r, c])
        lo = hi
    pair_point = np.concatenate(pair_point) if pair_point else np.zeros(0, np.int64)
    if pair_point.size:
        pair_block = np.concatenate(pair_block)
        d2 = np.empty(pair_point.size)
        sg = np.empty(pair_point.size, np.int64)
        uu = np.empty(pair_point.size)
        for lo in range(0, pair_point.size, chunk):
            sl = slice(lo, lo + chunk)
            d2[sl], sg[sl], uu[sl] = measure(pair_point[sl], pair_block[sl])
        # per point: the smallest distance, then the lowest segment (the brute force's argmin)
        pick = np.lexsort((sg, d2, pair_point))
        pt = pair_point[pick]
        head = np.r_[True, pt[1:] != pt[:-1]]
        pick, pt = pick[head], pt[head]
        better = (d2[pick] < best_d2[pt]) | ((d2[pick] == best_d2[pt]) & (sg[pick] < best_seg[pt]))
        pick, pt = pick[better], pt[better]
        best_seg[pt], best_u[pt] = sg[pick], uu[pick]
    return best_seg, best_u
