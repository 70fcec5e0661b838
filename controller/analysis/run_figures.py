"""Figures of one simulation run (matplotlib, Agg, ``Figure`` objects; no pyplot state).

``feed``: the planned feed along the path over the programmed feed, coloured by the
limit that binds the velocity-limit curve there (why it is slow).
``contour``: the commanded path in the XY plane coloured by the exact contour error, its
maximum the summary's ``max_contour_error_mm``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from controller.analysis.decimate import column_envelope
from controller.analysis.plots import BINDING_COLOURS, draw_feed_envelope, draw_programmed_feed, pixel_columns
from controller.planner import LimitReason
from controller.units import per_s_to_per_min

REASON_COLOURS = {r: BINDING_COLOURS[r.name] for r in LimitReason}  # the report's colours
RAMP_COLOUR = "#aec7e8"
#: Code of "below the limit: accelerating or braking" next to the LimitReason codes.
RAMP_CODE = max(int(r) for r in LimitReason) + 1
MAX_PLOT_POINTS = 20_000


def _decimate(n: int, keep: np.ndarray | None = None) -> np.ndarray:
    """Indices of at most MAX_PLOT_POINTS samples, keeping ``keep`` (e.g. extrema)."""
    if n <= MAX_PLOT_POINTS:
        return np.arange(n)
    idx = np.linspace(0, n - 1, MAX_PLOT_POINTS).astype(np.int64)
    if keep is not None:
        idx = np.union1d(idx, keep)
    return idx


def feed_figure(result) -> Figure:
    """Feed (mm/min) along the path s (mm) of a simulate result, coloured by the binding limit.

    Up to one IPO sample per pixel column (:func:`~controller.analysis.plots.pixel_columns`) the
    feed is a line in the colour of the limit it runs at (within 2 % of v_lim) or of the ramp;
    above, the per-column min–max band and time mean of
    :func:`~controller.analysis.plots.draw_feed_envelope`, the strip under it in the colour that
    holds longest in each column, and v_lim as its per-column maximum.
    """
    plan, samples = result.plan, result.samples
    vl = plan.limit
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    t = result.trajectory
    n_columns = pixel_columns(fig)
    envelope = t.s_mm.size > n_columns
    idx = np.arange(t.s_mm.size) if envelope else _decimate(
        t.s_mm.size, np.flatnonzero(np.r_[False, np.diff(np.sign(np.diff(t.feed_mm_s))) != 0, False]))
    k = np.clip(np.searchsorted(vl.s_mm, t.s_mm[idx]), 0, vl.s_mm.size - 1)
    reason = vl.reason[k]
    # at the limit (within 2 %): the limit's colour; below it: accelerating or braking
    at_limit = t.feed_mm_s[idx] >= 0.98 * vl.v_mm_s[k]
    feed_mm_min = per_s_to_per_min(t.feed_mm_s[idx])
    v_lim_mm_min = per_s_to_per_min(np.minimum(vl.v_mm_s, samples.feed_mm_s.max() * 1.2))
    if envelope:
        grid = fig.add_gridspec(2, 1, height_ratios=[12, 1])
        ax = fig.add_subplot(grid[0])
        strip = fig.add_subplot(grid[1], sharex=ax)
        code = np.where(at_limit, reason.astype(np.int64), RAMP_CODE)
        colour_of = {int(r): (r.name.lower().replace("_", " "), c) for r, c in REASON_COLOURS.items()}
        colour_of[RAMP_CODE] = ("accelerating / braking", RAMP_COLOUR)
        draw_feed_envelope(ax, strip, t.s_mm, feed_mm_min, code, colour_of, n_columns)
        centre, _, v_max, _ = column_envelope(vl.s_mm, v_lim_mm_min, n_columns, (float(t.s_mm[0]), float(t.s_mm[-1])))
        ax.plot(centre, v_max, color="grey", lw=0.5, alpha=0.8, drawstyle="steps-mid",
                label="velocity limit v_lim(s), max per column")
        ax.tick_params(labelbottom=False)
        strip.set_xlabel("path length s (mm)")
    else:
        ax = fig.add_subplot()
        pts = np.column_stack([t.s_mm[idx], feed_mm_min])
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        colours = [REASON_COLOURS[LimitReason(int(r))] if ok else RAMP_COLOUR
                   for r, ok in zip(reason[:-1], at_limit[:-1])]
        ax.add_collection(LineCollection(segs, colors=colours, linewidths=1.4))
        ax.plot(vl.s_mm, v_lim_mm_min, color="grey", lw=0.5, alpha=0.6, label="velocity limit v_lim(s)")
        for r, c in REASON_COLOURS.items():
            ax.plot([], [], color=c, lw=2, label=f"at the {r.name.lower().replace('_', ' ')} limit")
        ax.plot([], [], color=RAMP_COLOUR, lw=2, label="accelerating / braking (path a, j limits)")
        ax.set_xlabel("path length s (mm)")
    draw_programmed_feed(ax, samples.s_mm, per_s_to_per_min(samples.feed_mm_s), n_columns, color="black", lw=0.6)
    ax.set_xlim(0, max(t.s_mm[-1], 1e-9))
    ax.set_ylim(0, per_s_to_per_min(max(t.feed_mm_s.max(), np.median(samples.feed_mm_s))) * 1.25)
    ax.set_ylabel("feed (mm/min)")
    ax.set_title(f"{result.program.file}: feed along the path (cycle {result.metrics['cycle_time_s']:.2f} s, "
                 f"slowdown {result.metrics['slowdown']:.2f})")
    ax.legend(loc="upper right", fontsize=7, ncol=2)
    return fig


def contour_figure(result) -> Figure:
    """The commanded XY path (mm) of a simulate result, coloured by the contour error (µm).

    The colours are the exact contour error of the run's measures (``report.measures.contour``,
    the samples ``max_contour_error_mm`` of metrics.json is the maximum of), and the title and
    the marked worst point give that same key's value, so the figure and the summary show one
    number.  Segments are drawn in increasing error, so on a dense raster the worst ones stay on
    top.  Without an exact profile (no actual positions) the first-order contour error
    (``max_contour_error_first_order_mm``) is drawn and named.
    """
    t = result.trajectory
    profile = result.report.measures.contour
    if profile is not None and profile.s_mm.size:
        key, what = "max_contour_error_mm", "contour error of the drives"
        err_um = profile.error_mm * 1000.0
        pts = np.column_stack([np.interp(profile.s_mm, t.s_mm, t.pos_mm[:, i]) for i in range(2)])
    else:  # first order, at the kept rows
        key, what = "max_contour_error_first_order_mm", "first-order contour error"
        err_um = result.report.contour_first_order_mm * 1000.0
        pts = t.pos_mm[:, :2]
    idx = _decimate(err_um.size, np.array([int(np.argmax(err_um))]))
    pts, err_um = pts[idx], err_um[idx]
    max_um = result.metrics[key] * 1000.0
    fig = Figure(figsize=(8, 7), layout="constrained")
    ax = fig.add_subplot()
    segs = np.stack([pts[:-1], pts[1:]], axis=1)
    seg_um = np.maximum(err_um[:-1], err_um[1:])  # a segment shows the larger of its ends
    order = np.argsort(seg_um, kind="stable")
    lc = LineCollection(segs[order], array=seg_um[order], cmap="viridis", linewidths=1.6)
    lc.set_clim(0.0, max(max_um, 1e-12))
    ax.add_collection(lc)
    worst = int(np.argmax(err_um))
    ax.plot(*pts[worst], "o", mfc="none", mec="red", ms=10, mew=1.5, label=f"max {max_um:.1f} µm ({key})")
    ax.autoscale()
    ax.set_aspect("equal")
    fig.colorbar(lc, ax=ax, label=f"{what} (µm)")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{Path(result.program.file).name}: {what}\n(max {max_um:.1f} µm, as in metrics.json)", fontsize=10)
    return fig


def figure(result, kind: str) -> Figure:
    """``kind`` "feed" or "contour" of a simulate result (``Result.plot``)."""
    if kind == "feed":
        return feed_figure(result)
    if kind == "contour":
        return contour_figure(result)
    raise ValueError(f"unknown figure kind {kind!r} (feed, contour)")
