"""Figures of the paper study: :class:`~controller.study.paper_spec.StudyResult` -> ``matplotlib`` Figures.

Drawn like :mod:`controller.analysis.plots` (own Agg canvas, no pyplot) for the case
:data:`~controller.study.paper_spec.FIGURE_TOLERANCE_MM` / ``FIGURE_LOOKAHEAD``, the zone and
feed figures once per test piece (``study_<piece>_…`` for a piece other than the standard one):

- ``study_cycle_time_vs_er``: motion time (holds excluded) against the largest Er, original →
  compensated, one panel per piece, with the G642 and COMPCAD + G642 rows of the linear program;
- ``study_critical_zones``: Er in the worst zones of each original spline, before and after
  compensation (the paper's Fig. 9);
- ``study_feed_original_vs_compensated``: the feed along the CAM reference, with zooms on the
  worst Er zone and where the compensated program loses the most time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from controller.analysis import zone_comparison
from controller.analysis.plots import new_figure, zone_histogram_figure
from controller.study.paper_spec import (
    FIGURE_LOOKAHEAD, FIGURE_TOLERANCE_MM, KINDS, LINEAR_MODAL_WORDS, VARIANT_LABELS, StudyCase, StudyResult,
    motion_time_s, tolerance_um,
)
from controller.units import per_s_to_per_min

_COLOURS = {"linear": "0.35", "bspline": "#d62728", "cspline": "#1f77b4", "linear_g642": "#2ca02c",
            "linear_compcad": "#9467bd"}
_MARKERS = {20: "^", 100: "o"}


def cycle_time_figure(rows: Sequence[dict[str, Any]]) -> Figure:
    """Motion time (s, holds excluded) against the largest Er (µm, log scale), one panel per test
    piece, every variant and look-ahead (tolerance annotated); ``rows`` are the study's rows
    (:data:`controller.study.paper.ROW_KEYS`)."""
    pieces = list(dict.fromkeys(r["piece"] for r in rows))
    fig = new_figure(9.0 * len(pieces), 5.5)
    for ax, piece in zip(np.atleast_1d(fig.subplots(1, len(pieces))), pieces):
        _cycle_time_panel(ax, [r for r in rows if r["piece"] == piece], piece)
    return fig


def _cycle_time_panel(ax, rows: Sequence[dict[str, Any]], piece: str) -> None:
    for la in sorted({r["lookahead_blocks"] for r in rows}):
        group = [r for r in rows if r["lookahead_blocks"] == la]
        ls = "--" if la == 20 else "-"
        lin = next(r for r in group if r["variant"] == "linear")
        ax.axhline(lin["motion_time_s"], color=_COLOURS["linear"], lw=0.9, ls=ls,
                   label=f"G1 G64 (Er = 0 by definition), look-ahead {la}")
        series = [(kind, [next(r for r in group if r["variant"] == kind)], f"{kind}_comp") for kind in KINDS]
        series += [(v, [], v) for v in LINEAR_MODAL_WORDS]
        for name, first, variant in series:
            made = sorted((r for r in group if r["variant"] == variant), key=lambda r: -r["tolerance_um"])
            pts = first + made
            x = [max(r["max_er_error_mm"] * 1000.0, 0.1) for r in pts]
            y = [r["motion_time_s"] for r in pts]
            label = (f"{VARIANT_LABELS[name]}: original → compensated" if first else VARIANT_LABELS[name])
            ax.plot(x, y, color=_COLOURS[name], lw=0.8, ls=ls, marker=_MARKERS.get(la, "s"), ms=6,
                    label=f"{label}, look-ahead {la}")
            if first:
                ax.annotate("original", (x[0], y[0]), textcoords="offset points", xytext=(5, -10), fontsize=7,
                            color=_COLOURS[name])
            for r, xi, yi in zip(made, x[len(first):], y[len(first):]):
                ax.annotate(f"ε={r['tolerance_um']} µm", (xi, yi), textcoords="offset points", xytext=(5, 4),
                            fontsize=7, color=_COLOURS[name])
    ax.set_xscale("log")
    ax.set_xlabel("largest Er: controller path vs CAM points (µm, log scale)")
    ax.set_ylabel("motion time, feed + rapid (s; spindle run-up excluded)")
    ax.set_title(f"Motion time against interpolation error Er ({piece} test piece on kx10)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6, loc="upper right")


def critical_zones_figure(case: StudyCase, n_zones: int = 4) -> Figure:
    """The paper's Fig. 9 on our test piece: largest Er in the worst zones of each original
    spline, before and after compensation (zones matched on the CAM reference)."""
    runs = dict(zip(case.programs, case.comparison.runs))
    groups = []
    for kind in KINDS:
        before, after = runs[kind].er, runs[f"{kind}_comp"].er
        zones = before.stats(n_zones=n_zones).worst_zones
        groups.append((kind.upper(), zone_comparison(before, after, zones)))
    um = tolerance_um(case.tolerance_mm)
    return zone_histogram_figure(groups, tolerance_mm=case.tolerance_mm,
                                 title=f"Er in the {n_zones} worst zones of each original spline, before and after "
                                       f"compensation (ε = {um} µm)")


def _feed_on_reference(run) -> tuple[np.ndarray, np.ndarray]:
    """(CAM-reference position, feed mm/min) of a run's decimated feed: programs of different
    lengths line up on the common reference."""
    s, feed, _prog, _binding = run.feed
    order = np.argsort(run.er.s_mm, kind="stable")
    ref = np.interp(s, run.er.s_mm[order], run.er.ref_s_mm[order])
    return ref, per_s_to_per_min(feed)


#: Grid step (mm) and window (mm) of the lost-time search of the feed figure's second zoom.
LOST_TIME_STEP_MM = 0.05
LOST_TIME_WINDOW_MM = 4.0


def _lost_time_at(orig, comp, exclude_mm: Sequence[float], exclude_half_mm: float) -> float:
    """Reference position where the compensated run loses the most time against the original
    (time per mm, 1/v, summed over LOST_TIME_WINDOW_MM), away from ``exclude_mm`` and the ends."""
    curves = [_feed_on_reference(run) for run in (orig, comp)]
    lo = max(float(c[0].min()) for c in curves) + 20.0
    hi = min(float(c[0].max()) for c in curves) - 20.0
    grid = np.arange(lo, hi, LOST_TIME_STEP_MM)
    if grid.size < 2:
        return 0.5 * (lo + hi)
    dt = []
    for ref, feed in curves:
        order = np.argsort(ref, kind="stable")
        v = np.interp(grid, ref[order], feed[order])
        dt.append(LOST_TIME_STEP_MM / np.maximum(v, 1.0))
    n = max(1, int(round(LOST_TIME_WINDOW_MM / LOST_TIME_STEP_MM)))
    lost = np.convolve(dt[1] - dt[0], np.ones(n), mode="same")
    for x in exclude_mm:
        lost[np.abs(grid - x) < exclude_half_mm] = -np.inf
    return float(grid[int(np.argmax(lost))])


def feed_figure(cases: Sequence[StudyCase], tolerance_mm: float = FIGURE_TOLERANCE_MM,
                zoom_mm: float = 6.0) -> Figure:
    """Feed (mm/min) along the path, original vs compensated (both look-aheads), one row per
    spline kind: the whole path, a zoom (± ``zoom_mm``) on the worst Er zone of the original and
    a zoom where the compensated program loses the most time."""
    fig = new_figure(15.0, 8.0)
    axes = fig.subplots(len(KINDS), 3, gridspec_kw={"width_ratios": (2.0, 1.0, 1.0)})
    sel = sorted((c for c in cases if math.isclose(c.tolerance_mm, tolerance_mm)), key=lambda c: -c.lookahead_blocks)
    styles = {("orig", 100): ("0.2", "-"), ("comp", 100): ("#d62728", "-"),
              ("orig", 20): ("0.55", ":"), ("comp", 20): ("#ff9896", ":")}
    feed_top = 0.0
    for row_axes, kind in zip(axes, KINDS):
        first = dict(zip(sel[0].programs, sel[0].comparison.runs))
        er = first[kind].er
        zones = er.stats(n_zones=1).worst_zones
        zone_at = float(np.interp(zones[0].s_peak_mm, er.s_mm, er.ref_s_mm)) if zones else 0.0
        lost_at = _lost_time_at(first[kind], first[f"{kind}_comp"], [zone_at], zoom_mm)
        for case in sel:
            runs = dict(zip(case.programs, case.comparison.runs))
            for tag, variant in (("orig", kind), ("comp", f"{kind}_comp")):
                ref, feed = _feed_on_reference(runs[variant])
                feed_top = max(feed_top, per_s_to_per_min(float(np.median(runs[variant].feed[2]))))
                t = motion_time_s(runs[variant].metrics)
                colour, ls = styles.get((tag, case.lookahead_blocks), ("k", "-"))
                label = (f"{'original' if tag == 'orig' else f'compensated ε={tolerance_um(tolerance_mm)} µm'}, "
                         f"look-ahead {case.lookahead_blocks} ({t:.2f} s motion)")
                for ax in row_axes:
                    ax.plot(ref, feed, color=colour, ls=ls, lw=0.7, label=label)
        whole, zoom, lost = row_axes
        whole.set_title(f"{kind.upper()}: feed along the path (the G0 approach at the start is off scale)",
                        fontsize=9)
        zoom.set_xlim(zone_at - zoom_mm, zone_at + zoom_mm)
        zoom.set_title(f"worst Er zone of the original {kind.upper()}", fontsize=9)
        lost.set_xlim(lost_at - zoom_mm, lost_at + zoom_mm)
        lost.set_title(f"where compensated {kind.upper()} loses most time", fontsize=9)
        for ax in row_axes:
            ax.set_ylim(0.0, 1.12 * feed_top)
            ax.set_xlabel("position along the CAM reference (mm)")
            ax.set_ylabel("feed (mm/min)")
            ax.grid(alpha=0.3)
        whole.legend(fontsize=7, loc="lower left", ncol=2)
    return fig


def figures(result: StudyResult) -> dict[str, Figure]:
    """``{file stem: Figure}`` of the study (drawn for :data:`FIGURE_TOLERANCE_MM` where one case is
    shown; the zone and feed figures once per piece, ``study_<piece>_…`` for pieces other than
    "standard")."""
    out = {"study_cycle_time_vs_er": cycle_time_figure(result.rows)}
    for piece in dict.fromkeys(c.piece for c in result.cases):
        cases = [c for c in result.cases if c.piece == piece]
        tols = sorted({c.tolerance_mm for c in cases})
        tol = min(tols, key=lambda t: abs(t - FIGURE_TOLERANCE_MM))
        las = sorted({c.lookahead_blocks for c in cases})
        la = min(las, key=lambda n: abs(n - FIGURE_LOOKAHEAD))
        stem = "study" if piece == "standard" else f"study_{piece}"
        out[f"{stem}_critical_zones"] = critical_zones_figure(result.case(tol, la, piece))
        out[f"{stem}_feed_original_vs_compensated"] = feed_figure(cases, tol)
    return out
