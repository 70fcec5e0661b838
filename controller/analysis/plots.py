"""Analysis: figures of a run or a comparison -> ``matplotlib.figure.Figure``.

Every function builds a new ``Figure`` with an Agg canvas and returns it; nothing touches
``matplotlib.pyplot`` or its global state, so the functions are safe in threads, workers and
tests.  Callers save with ``fig.savefig(path)`` (the report embeds them as PNG).

Large arrays (10⁶–10⁷ IPO samples) are decimated before drawing, **keeping the extrema**
(:mod:`controller.analysis.decimate`: the minimum and maximum of each equal-count bin, in their
original order), so a 1-cycle spike stays visible at any zoom.  Paths keep the per-bin extrema
of both plotted coordinates; the zoom panels redraw the zone from the full data.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from controller.analysis.decimate import DEFAULT_BINS, column_envelope, column_mode, decimate_minmax, minmax_indices
from controller.nearest import Curve
from controller.analysis.error_profiles import ErrorProfile, Zone, ZoneComparison
from controller.analysis.measure import RunArrays, RunMeasures
from controller.analysis.slowdown import FeedHistogram
from controller.units import per_s_to_per_min

UM_PER_MM = 1000.0
_PLANES = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
_AXIS_NAMES = "XYZ"
BINDING_COLOURS = {
    "FEED": "#2ca02c", "AXIS_VELOCITY": "#17becf", "CENTRIPETAL_ACCEL": "#ff7f0e",
    "CENTRIPETAL_JERK": "#d62728", "KNEE": "#9467bd", "STOP": "#000000", "CHORD_ERROR": "#8c564b",
    "LOOKAHEAD": "#1f77b4", "TRANSITION_JERK": "#e377c2", "KNEE_JERK": "#bcbd22",
}


def new_figure(width_in: float = 10.0, height_in: float = 5.0) -> Figure:
    """A Figure with its own Agg canvas (no pyplot)."""
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig



def pixel_columns(fig: Figure) -> int:
    """Pixel columns of a figure at its own dpi (width in × dpi): above this many samples a curve
    along the path is drawn as a per-column envelope (:func:`draw_feed_envelope`)."""
    return max(int(fig.get_figwidth() * fig.dpi), 1)


def draw_programmed_feed(ax, s_mm: np.ndarray, feed_mm_min: np.ndarray, n_columns: int, **style) -> None:
    """The programmed feed (mm/min) along s (mm), dashed: a line up to ``n_columns`` samples, else
    its per-column minimum and maximum as two step lines (a program alternating cutting feeds
    and rapids would otherwise fill the figure with vertical strokes)."""
    s = np.asarray(s_mm, dtype=float)
    if s.size <= n_columns:
        ax.plot(s, feed_mm_min, ls="--", label="programmed feed", **style)
        return
    centre, lo, hi, _ = column_envelope(s, feed_mm_min, n_columns)
    ax.plot(centre, hi, ls="--", drawstyle="steps-mid", label="programmed feed (max, min per column)", **style)
    ax.plot(centre, lo, ls="--", drawstyle="steps-mid", **style)


def draw_feed_envelope(ax, strip, s_mm: np.ndarray, feed_mm_min: np.ndarray, code: np.ndarray | None,
                       colour_of: dict[int, tuple[str, str]], n_columns: int, *, every_cycle: bool = True) -> None:
    """A long run's feed as what it is per pixel column: the min–max band and the time-weighted
    mean feed; below it (``strip``, an axes sharing x) the binding limit that holds longest in
    each column (legend entries "strip: <limit>" on ``ax``).  With ``every_cycle`` False (the
    samples are a min/max decimation, e.g. a comparison digest) the band is still exact, but no
    mean is drawn and the strip shows the limit at each column's slowest sample.

    Parameters
    ----------
    ax, strip : matplotlib Axes
        The feed axes and a thin axes under it (its y axis is hidden).
    s_mm, feed_mm_min : ndarray, shape (N,)
        Path position (mm) and feed (mm/min), one sample per IPO cycle (so a column's mean is the
        mean over time) if ``every_cycle``.
    code : ndarray of int, shape (N,), optional
        A non-negative code per sample (the binding limit); ``colour_of`` code -> (label, colour).
    n_columns : int
        Number of columns over the s range (:func:`pixel_columns`).
    """
    s = np.asarray(s_mm, dtype=float)
    x_range = (float(s.min()), float(s.max())) if s.size else (0.0, 1.0)
    centre, lo, hi, mean = column_envelope(s, feed_mm_min, n_columns, x_range)
    ax.fill_between(centre, lo, hi, color="#9ecae1", lw=0, step="mid",
                    label="feed: min–max in each pixel column")
    for edge in (lo, hi):  # the band's edges, visible where it is one pixel thin (constant feed)
        ax.plot(centre, edge, color="#6baed6", lw=0.6, drawstyle="steps-mid")
    if every_cycle:
        ax.plot(centre, mean, color="#08519c", lw=0.8, drawstyle="steps-mid", label="feed: time mean per column")
    width = (x_range[1] - x_range[0]) / n_columns if x_range[1] > x_range[0] else 1.0
    if code is not None and s.size:
        if every_cycle:
            mode = column_mode(s, code, n_columns, x_range)
        else:  # the code at each column's slowest sample
            col = np.clip(((s - x_range[0]) / width).astype(np.int64), 0, n_columns - 1)
            order = np.lexsort((feed_mm_min, col))  # by column, then feed: each column's first is its slowest
            first = order[np.r_[True, col[order][1:] != col[order][:-1]]]
            mode = np.full(n_columns, -1, dtype=np.int64)
            mode[col[first]] = np.asarray(code, dtype=np.int64)[first]
        shown = mode >= 0
        strip.bar(centre[shown], 1.0, width=width, color=[colour_of[int(c)][1] for c in mode[shown]], lw=0)
        for c in sorted(set(int(c) for c in mode[shown])):  # legend entries on the feed axes
            ax.add_patch(Rectangle((0, 0), 0, 0, color=colour_of[c][1], label=f"strip: {colour_of[c][0]}"))
        strip.set_ylabel("limit", fontsize=7, rotation=0, ha="right", va="center")
    strip.set_yticks([])
    strip.set_ylim(0.0, 1.0)
    strip.set_xlim(*x_range)


def _path_indices(xy: np.ndarray, n_bins: int) -> np.ndarray:
    return np.union1d(minmax_indices(xy[:, 0], n_bins), minmax_indices(xy[:, 1], n_bins))


def _plane(pos_mm: np.ndarray, plane: str) -> np.ndarray:
    if plane not in _PLANES:
        raise ValueError(f"plane must be one of {sorted(_PLANES)}, got {plane!r}")
    return np.asarray(pos_mm, dtype=float)[:, list(_PLANES[plane])]


def zoom_boxes(s_mm: np.ndarray, pos_mm: np.ndarray, zones: Sequence[Zone], *, plane: str = "xy",
               margin_mm: float = 0.5, max_span_mm: float = 2.0) -> list[tuple[float, float, float, float]]:
    """Square plot windows ``(x0, x1, y0, y1)`` (mm, in ``plane``) around zones.

    Parameters
    ----------
    s_mm : ndarray, shape (N,)
        Parameter of the samples of ``pos_mm`` (the s the zones refer to), non-decreasing.
    pos_mm : ndarray, shape (N, 3)
    zones : sequence of Zone
    margin_mm : float
        Added on every side.
    max_span_mm : float
        Only the part of a zone within ± this (in s) of its peak is framed, so a long zone still
        gives a zoom.
    """
    xy = _plane(pos_mm, plane)
    s_mm = np.asarray(s_mm, dtype=float)
    boxes = []
    for zone in zones:  # one per zone
        peak = zone.s_peak_mm if np.isfinite(zone.s_peak_mm) else 0.5 * (zone.s_start_mm + zone.s_end_mm)
        lo_s, hi_s = max(zone.s_start_mm, peak - max_span_mm), min(zone.s_end_mm, peak + max_span_mm)
        a, b = np.searchsorted(s_mm, [lo_s, hi_s], side="left")
        part = xy[max(a - 1, 0):min(b + 1, len(xy))]
        if part.size == 0:
            continue
        lo, hi = part.min(axis=0) - margin_mm, part.max(axis=0) + margin_mm
        half = 0.5 * float(np.max(hi - lo))
        mid = 0.5 * (lo + hi)
        boxes.append((mid[0] - half, mid[0] + half, mid[1] - half, mid[1] + half))
    return boxes


def paths_figure(paths: Sequence[tuple[str, np.ndarray]], *, reference_mm: np.ndarray | None = None,
                 zoom_boxes_mm: Sequence[tuple[float, float, float, float]] = (), plane: str = "xy",
                 title: str = "", n_bins: int = DEFAULT_BINS) -> Figure:
    """Paths overlaid (several programs), with zoom panels on the worst zones.

    Parameters
    ----------
    paths : sequence of (name, pos_mm (N, 3))
        The paths to overlay (controller paths, actual positions, ...).
    reference_mm : ndarray, shape (K, 3), optional
        The CAM points, drawn as a thin polyline with markers in the zooms.
    zoom_boxes_mm : sequence of (x0, x1, y0, y1)
        Zoom windows (see :func:`zoom_boxes`); at most 4 are drawn, under the overview.
    plane : {"xy", "xz", "yz"}
    """
    if plane not in _PLANES:
        raise ValueError(f"plane must be one of {sorted(_PLANES)}, got {plane!r}")
    boxes = list(zoom_boxes_mm)[:4]
    fig = new_figure(10.0, 9.0 if boxes else 6.5)
    grid = fig.add_gridspec(2 if boxes else 1, max(len(boxes), 1), height_ratios=[2, 1] if boxes else [1])
    main = fig.add_subplot(grid[0, :])
    zooms = [fig.add_subplot(grid[1, k]) for k in range(len(boxes))]
    h, v = (_AXIS_NAMES[i] for i in _PLANES[plane])
    series = [(name, _plane(p, plane)) for name, p in paths]
    ref = None if reference_mm is None else _plane(reference_mm, plane)
    if ref is not None:
        idx = _path_indices(ref, n_bins)
        main.plot(ref[idx, 0], ref[idx, 1], color="0.6", lw=0.6, label="CAM points", zorder=1)
    for name, xy in series:
        idx = _path_indices(xy, n_bins)
        main.plot(xy[idx, 0], xy[idx, 1], lw=0.9, label=name)
    for k, (ax, (x0, x1, y0, y1)) in enumerate(zip(zooms, boxes)):
        _draw_zoom(ax, series, ref, (x0, x1, y0, y1), n_bins)
        ax.set_title(f"zoom {k + 1}", fontsize=9)
        # a frame only (clipped to the axes): connector lines to the panels would cross the overview
        main.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="0.2", lw=0.9))
        main.annotate(str(k + 1), (x1, y1), fontsize=9, fontweight="bold")
    main.set_aspect("equal", adjustable="datalim")
    main.set_xlabel(f"{h} (mm)")
    main.set_ylabel(f"{v} (mm)")
    main.legend(loc="best", fontsize=8)
    main.set_title(title or "Paths")
    return fig


def _draw_zoom(ax, series, ref, box, n_bins) -> None:
    x0, x1, y0, y1 = box
    pad_x, pad_y = 0.5 * (x1 - x0), 0.5 * (y1 - y0)

    def inside(xy):
        m = (xy[:, 0] >= x0 - pad_x) & (xy[:, 0] <= x1 + pad_x) & (xy[:, 1] >= y0 - pad_y) & (xy[:, 1] <= y1 + pad_y)
        # keep one neighbour on each side so lines leave the window instead of ending in it
        m[:-1] |= m[1:]
        m[1:] |= m[:-1].copy()
        return np.where(m, xy[:, 0], np.nan), np.where(m, xy[:, 1], np.nan)

    if ref is not None:
        rx, ry = inside(ref)
        ax.plot(rx, ry, color="0.45", lw=0.7, ls=":", marker="x", ms=5, mew=1.0, label="CAM points")
    for _, xy in series:
        px, py = inside(xy)
        keep = ~np.isnan(px)
        idx = np.flatnonzero(keep)
        if idx.size > 2 * n_bins:
            sub = _path_indices(xy[idx], n_bins)
            px, py = np.full(px.shape, np.nan), np.full(py.shape, np.nan)
            px[idx[sub]], py[idx[sub]] = xy[idx[sub], 0], xy[idx[sub], 1]
        ax.plot(px, py, lw=1.0)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=7)


def _profile_arrays(item) -> tuple[str, np.ndarray, np.ndarray]:
    name, data = item[0], item[1:]
    if len(data) == 1 and isinstance(data[0], ErrorProfile):
        return name, data[0].s_mm, data[0].error_mm
    s, e = data
    return name, np.asarray(s, dtype=float), np.asarray(e, dtype=float)


def error_figure(profiles: Sequence[tuple], *, zones: Sequence[Zone] = (), tolerance_mm: float | None = None,
                 title: str = "", n_bins: int = DEFAULT_BINS) -> Figure:
    """Error along the path, in µm, for one or more profiles (above one sample per pixel
    column, each profile is its per-column maximum over a light min–max band).

    Parameters
    ----------
    profiles : sequence of (name, ErrorProfile) or (name, s_mm (N,), error_mm (N,))
    zones : sequence of Zone
        Shaded and numbered (e.g. the worst zones of the first profile).
    tolerance_mm : float, optional
        Drawn as a horizontal line (e.g. the CAM tolerance, 0.025 mm).
    """
    fig = new_figure(10.0, 4.5)
    ax = fig.add_subplot()
    n_columns = pixel_columns(fig)
    for item in profiles:
        name, s, e = _profile_arrays(item)
        if s.size > n_columns:  # more samples than pixels: the per-column maximum and the min–max band
            centre, lo, hi, _ = column_envelope(s, e, n_columns)
            (line,) = ax.plot(centre, hi * UM_PER_MM, lw=0.8, drawstyle="steps-mid", label=f"{name} (max per column)")
            ax.fill_between(centre, lo * UM_PER_MM, hi * UM_PER_MM, color=line.get_color(), alpha=0.2, lw=0,
                            step="mid")
        else:
            ax.plot(s, e * UM_PER_MM, lw=0.8, label=name)
    for k, zone in enumerate(zones):
        ax.axvspan(zone.s_start_mm, zone.s_end_mm, color="tab:red", alpha=0.12, lw=0)
        ax.annotate(str(k + 1), (zone.s_peak_mm if np.isfinite(zone.s_peak_mm) else zone.s_start_mm,
                                 zone.value_mm * UM_PER_MM), fontsize=8, color="tab:red")
    if tolerance_mm is not None:
        ax.axhline(tolerance_mm * UM_PER_MM, color="k", ls="--", lw=0.8, label=f"tolerance {tolerance_mm * UM_PER_MM:g} µm")
    ax.set_xlabel("path position s (mm)")
    ax.set_ylabel("error (µm)")
    ax.set_ylim(bottom=0.0)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or "Error along the path", fontsize=10)
    ax.grid(alpha=0.3)
    return fig


def feed_figure(s_mm: np.ndarray, feed_mm_s: np.ndarray, feed_prog_mm_s: np.ndarray,
                binding: np.ndarray | None = None, names: dict[int, str] | None = None, *,
                title: str = "", n_bins: int = DEFAULT_BINS, every_cycle: bool = True) -> Figure:
    """Feed along the path coloured by the binding limit, with the programmed feed (drawn in
    mm/min, the unit of F and of every vcnc figure and table).

    Parameters
    ----------
    s_mm, feed_mm_s, feed_prog_mm_s : ndarray, shape (N,)
        Path position (mm), feed and programmed feed (mm/s) per IPO cycle.
    binding : ndarray of int, shape (N,), optional
        Binding-limit code per cycle (>= 0), ``names`` code -> name (the colours of
        ``BINDING_COLOURS``).  Up to one sample per pixel column (:func:`pixel_columns`) the feed
        is a line, min/max-decimated, each piece between two kept samples in the colour of the
        limit at its end sample; above, it is the per-column envelope of
        :func:`draw_feed_envelope` (min–max band, time mean, binding-limit strip).
    every_cycle : bool
        False when the samples are not one per IPO cycle (a min/max-decimated digest): no time
        mean, and the strip gives the limit at each column's slowest sample.
    """
    s = np.asarray(s_mm, dtype=float)
    feed = per_s_to_per_min(np.asarray(feed_mm_s, dtype=float))
    names = names or {}
    fig = new_figure(10.0, 4.5)
    n_columns = pixel_columns(fig)
    envelope = s.size > n_columns
    if envelope:  # more samples than pixels: a band per column, not overplotted lines
        grid = fig.add_gridspec(2, 1, height_ratios=[12, 1])
        ax = fig.add_subplot(grid[0])
        strip = fig.add_subplot(grid[1], sharex=ax)
    else:
        ax = fig.add_subplot()
    draw_programmed_feed(ax, s, per_s_to_per_min(np.asarray(feed_prog_mm_s, dtype=float)), n_columns,
                         color="0.5", lw=0.8)
    code = None if binding is None else np.asarray(binding, dtype=np.int64)
    colour_of = {}
    if code is not None:
        palette = iter(["#e377c2", "#7f7f7f", "#bcbd22", "#aec7e8", "#ffbb78"] * 4)
        for c in np.unique(code):  # one entry per binding limit
            name = names.get(int(c), str(int(c)))
            colour_of[int(c)] = (name, BINDING_COLOURS.get(name.upper()) or BINDING_COLOURS.get(name)
                                 or next(palette))
    idx = minmax_indices(feed, n_bins)
    if envelope:
        draw_feed_envelope(ax, strip, s, feed, code, colour_of, n_columns, every_cycle=every_cycle)
        ax.tick_params(labelbottom=False)
        ax.autoscale_view()
    elif code is None or idx.size < 2:
        ax.plot(s[idx], feed[idx], lw=0.9, label="feed")
    else:
        segments = np.stack([np.column_stack([s[idx[:-1]], feed[idx[:-1]]]),
                             np.column_stack([s[idx[1:]], feed[idx[1:]]])], axis=1)
        seg_code = code[idx[1:]]
        ax.add_collection(LineCollection(segments, colors=[colour_of[int(c)][1] for c in seg_code], linewidths=1.6))
        for name, colour in colour_of.values():
            ax.plot([], [], color=colour, lw=2.0, label=name)
        ax.autoscale_view()
    (strip if envelope else ax).set_xlabel("path position s (mm)")
    ax.set_ylabel("feed (mm/min)")
    ax.set_ylim(bottom=0.0)
    ax.legend(loc="lower right", fontsize=8, ncol=3)
    ax.set_title(title or "Feed along the path (colour: binding limit)")
    ax.grid(alpha=0.3)
    return fig


def zone_histogram_figure(groups: Sequence[tuple[str, Sequence[ZoneComparison]]], *,
                          tolerance_mm: float | None = None, title: str = "") -> Figure:
    """Before/after error per critical zone, as bars (the paper's Fig. 9).

    Parameters
    ----------
    groups : sequence of (name, sequence of ZoneComparison)
        E.g. ``[("BSPLINE", zone_comparison(...)), ("CSPLINE", ...)]``; one pair of bars per zone.
    tolerance_mm : float, optional
        Horizontal line (e.g. 0.025 mm).
    """
    labels, before, after = [], [], []
    for name, rows in groups:
        for row in rows:
            labels.append(f"{name}\n{row.label}")
            before.append(row.before_mm * UM_PER_MM)
            after.append(row.after_mm * UM_PER_MM)
    fig = new_figure(max(6.0, 1.1 * len(labels) + 2.0), 4.5)
    ax = fig.add_subplot()
    x = np.arange(len(labels))
    width = 0.38
    bars_b = ax.bar(x - width / 2, before, width, label="before compensation", color="#d62728")
    bars_a = ax.bar(x + width / 2, after, width, label="after compensation", color="#1f77b4")
    ax.bar_label(bars_b, fmt="%.0f", fontsize=7)
    ax.bar_label(bars_a, fmt="%.0f", fontsize=7)
    if tolerance_mm is not None:
        ax.axhline(tolerance_mm * UM_PER_MM, color="k", ls="--", lw=0.8, label=f"tolerance {tolerance_mm * UM_PER_MM:g} µm")
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylabel("largest error in the zone (µm)")
    ax.legend(fontsize=8)
    ax.set_title(title or "Errors before and after compensation in the critical zones")
    ax.grid(axis="y", alpha=0.3)
    return fig


def zone_bars_figure(labels: Sequence[str], series: Sequence[tuple[str, Sequence[float]]], *,
                     tolerance_mm: float | None = None, title: str = "", note: str = "") -> Figure:
    """One group of bars per zone, one bar per program: the largest error of each in the zone.

    Parameters
    ----------
    labels : sequence of str
        Zone labels (x ticks), e.g. ``"zone 1\nCAM s 10–12 mm"``.
    series : sequence of (name, values_mm (len(labels),))
        Per program, its largest error in each zone, mm (drawn in µm).
    tolerance_mm : float, optional
        Horizontal line.
    note : str
        A line under the title saying how the zones were chosen.
    """
    n = max(len(series), 1)
    fig = new_figure(min(max(6.0, (0.35 * n + 0.6) * len(labels) + 2.0), 12.8), 4.8)  # <= 1280 px
    ax = fig.add_subplot()
    x = np.arange(len(labels))
    width = 0.8 / n
    for k, (name, values) in enumerate(series):
        bars = ax.bar(x - 0.4 + (k + 0.5) * width, np.asarray(values, dtype=float) * UM_PER_MM, width, label=name)
        ax.bar_label(bars, fmt="%.1f", fontsize=7)
    if tolerance_mm is not None:
        ax.axhline(tolerance_mm * UM_PER_MM, color="k", ls="--", lw=0.8, label=f"tolerance {tolerance_mm * UM_PER_MM:g} µm")
    ax.set_xticks(x, labels, fontsize=7)
    ax.set_ylabel("largest error in the zone (µm)")
    ax.legend(fontsize=8)
    ax.set_title((title or "Largest error per zone") + (f"\n{note}" if note else ""), fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    return fig


def feed_histogram_figure(histograms: Sequence[tuple[str, FeedHistogram]], *, title: str = "") -> Figure:
    """Time share per feed-ratio bin, one bar series per program."""
    fig = new_figure(10.0, 4.0)
    ax = fig.add_subplot()
    if histograms:
        edges = histograms[0][1].edges_r
        labels = [f"{lo * 100:.0f}–{hi * 100:.0f} %" if np.isfinite(hi) else f"≥ {lo * 100:.0f} %"
                  for lo, hi in zip(edges[:-1], edges[1:])]
        x = np.arange(len(labels))
        width = 0.8 / len(histograms)
        for k, (name, h) in enumerate(histograms):
            ax.bar(x - 0.4 + (k + 0.5) * width, h.time_share * 100.0, width, label=name)
        ax.set_xticks(x, labels, fontsize=7, rotation=30)
        ax.legend(fontsize=8)
    ax.set_xlabel("feed / programmed feed")
    ax.set_ylabel("share of cutting time (%)")
    ax.set_title(title or "Time-weighted feed histogram")
    ax.grid(axis="y", alpha=0.3)
    return fig


def run_figures(name: str, run: RunArrays, measures: RunMeasures, *, path: Curve | None = None,
                cam: Curve | None = None, tolerance_mm: float | None = None,
                n_zoom: int = 3) -> list[tuple[str, Figure]]:
    """The standard figures of one run, as ``(caption, Figure)`` for :func:`~controller.analysis.html_report.write_report`.

    Paths (controller path or set-points, actual, CAM points) with zooms on the worst Er zones
    (else the worst total or contour zones), the errors along the path, the feed coloured by the
    binding limit and the feed histogram.
    """
    figures: list[tuple[str, Figure]] = []
    base = path if path is not None else Curve.from_samples(run.s_mm, run.pos_mm, run.line)
    worst = next((p for p in (measures.interpolation, measures.total, measures.contour) if p is not None), None)
    zones = worst.stats(n_zones=n_zoom).worst_zones if worst is not None else ()
    series = [(f"{name}: {'controller path' if path is not None else 'set-points'}", base.pos_mm)]
    if run.act_mm is not None:
        series.append((f"{name}: actual", run.act_mm))
    figures.append((f"{name}: paths and worst zones", paths_figure(
        series, reference_mm=None if cam is None else cam.pos_mm,
        zoom_boxes_mm=zoom_boxes(base.s_mm, base.pos_mm, zones), title=f"{name}: paths")))
    profiles = [(label, p) for label, p in (("Er (path vs CAM)", measures.interpolation),
                                            ("contour (actual vs path)", measures.contour),
                                            ("total (actual vs CAM)", measures.total)) if p is not None]
    if profiles:
        figures.append((f"{name}: errors along the path", error_figure(
            profiles, zones=zones if worst is measures.interpolation else (), tolerance_mm=tolerance_mm,
            title=f"{name}: errors along the path")))
    figures.append((f"{name}: feed and binding limit", feed_figure(
        run.s_mm, run.feed_mm_s, run.feed_prog_mm_s, run.binding, run.names, title=f"{name}: feed")))
    figures.append((f"{name}: feed histogram", feed_histogram_figure(
        [(name, measures.slowdown.histogram)], title=f"{name}: time-weighted feed histogram")))
    return figures
