"""Figures: every function returns a Figure without pyplot."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure

from controller.analysis import plots
from controller.analysis.error_profiles import ErrorProfile, Zone, ZoneComparison
from controller.analysis.slowdown import FeedHistogram
from matplotlib.collections import LineCollection, PolyCollection
from controller.units import per_s_to_per_min
from matplotlib.colors import to_rgb


def test_figures_are_figures():
    s = np.linspace(0, 100, 200_000)
    pos = np.column_stack([s, np.sin(s / 5), 0 * s])
    zone = Zone(40.0, 45.0, (12, 13), 0.2, 42.0)
    boxes = plots.zoom_boxes(s, pos, [zone], margin_mm=0.5)
    # the zone within ±2 mm of its peak (s = 42), plus the margin
    assert len(boxes) == 1 and boxes[0][0] == pytest.approx(39.5, abs=1e-3) and boxes[0][1] == pytest.approx(44.5, abs=1e-3)
    feed = 80 - 30 * np.exp(-((s - 42) ** 2))
    binding = np.where(feed < 79, 2, 0)
    profile = ErrorProfile(s, np.abs(np.sin(s)) * 1e-3, np.ones(s.size, int), s)
    figs = [
        plots.paths_figure([("a", pos), ("b", pos + 0.01)], reference_mm=pos[::1000], zoom_boxes_mm=boxes),
        plots.paths_figure([("a", pos)], plane="xz"),
        plots.error_figure([("Er", profile), ("E", s, 0.5 * profile.error_mm)], zones=[zone], tolerance_mm=0.025),
        plots.feed_figure(s, feed, np.full(s.size, 80.0), binding, {0: "FEED", 2: "CENTRIPETAL_ACCEL"}),
        plots.feed_figure(s, feed, np.full(s.size, 80.0)),
        plots.zone_histogram_figure([("BSPLINE", [ZoneComparison("zone 1", (3,), 0, 1, 1.1, 0.02)]),
                                     ("CSPLINE", [ZoneComparison("zone 1", (5,), 0, 1, 0.45, 0.01)])],
                                    tolerance_mm=0.025),
        plots.feed_histogram_figure([("p", FeedHistogram(np.array([0, 0.5, 1.0, np.inf]),
                                                         np.array([0.2, 0.3, 0.5]), np.array([0.1, 0.3, 0.6])))]),
    ]
    for fig in figs:
        assert isinstance(fig, Figure)
        fig.canvas.draw()  # renders with Agg
    with pytest.raises(ValueError, match="plane"):
        plots.paths_figure([("a", pos)], plane="xx")


def test_analysis_does_not_import_pyplot():
    code = ("import sys, controller.analysis, controller.analysis.plots, controller.analysis.html_report, "
            "controller.analysis.run_figures, controller.analysis.path_figure; "
            "print('matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_long_feed_is_a_column_envelope_with_the_report_colours():


    n = 300_000
    s = np.linspace(0.0, 3000.0, n)
    feed = 80.0 - 60.0 * (np.sin(s / 3.0) > 0.9)
    feed[123_456] = 95.0  # one fast cycle and one stop survive the envelope
    feed[200_001] = 0.0
    binding = np.where(feed < 79, 2, 0)
    fig = plots.feed_figure(s, feed, np.full(n, 80.0), binding, {0: "feed", 2: "centripetal_accel"})
    ax, strip = fig.axes
    (band,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
    y = np.concatenate([p.vertices[:, 1] for p in band.get_paths()])
    assert y.max() == pytest.approx(per_s_to_per_min(95.0)) and y.min() == 0.0
    assert not [c for c in ax.collections if isinstance(c, LineCollection)]
    # the strip takes the report's colour of each limit, whatever the case of its name
    colours = {tuple(p.get_facecolor()[:3]) for p in strip.patches}
    assert colours <= {to_rgb(plots.BINDING_COLOURS["FEED"]), to_rgb(plots.BINDING_COLOURS["CENTRIPETAL_ACCEL"])}
    assert len(colours) == 2


def test_long_programmed_feed_is_its_column_min_and_max():
    n = 200_000
    s = np.linspace(0.0, 2000.0, n)
    prog = np.where((np.arange(n) // 7) % 2 == 0, 5.0, 500.0)  # cutting feed / rapid, alternating fast
    fig = plots.feed_figure(s, np.minimum(prog, 100.0), prog)
    ax = fig.axes[0]
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert len(dashed) == 2 and all(ln.get_xdata().size == plots.pixel_columns(fig) for ln in dashed)
    top, bottom = sorted(dashed, key=lambda ln: -np.nanmax(ln.get_ydata()))
    assert np.nanmax(top.get_ydata()) == pytest.approx(per_s_to_per_min(500.0))
    assert np.nanmin(bottom.get_ydata()) == pytest.approx(per_s_to_per_min(5.0))
