"""The figures of ``vcnc simulate --plot``: the contour figure shows the summary's number (the
same metrics.json key), and a long run's feed is a per-pixel-column envelope, not a blob."""

import numpy as np
import pytest
from matplotlib.collections import LineCollection, PolyCollection

from controller.analysis import run_figures
from controller.analysis.plots import pixel_columns
from controller.nc import read_program
from controller.simulate import simulate
from controller.units import per_s_to_per_min


@pytest.fixture(scope="module")
def long_run():
    return simulate("programs/testpiece_linear.mpf", "kx10")


@pytest.fixture(scope="module")
def short_run():
    prog = read_program("t.mpf", text="G1 X10 F3000\nG2 X20 Y0 I5 J0\nM30", dialect="sinumerik")
    return simulate(prog, "kx10")


@pytest.mark.parametrize("which", ["long_run", "short_run"])
def test_contour_figure_shows_the_metrics_value(which, request):
    result = request.getfixturevalue(which)
    fig = run_figures.figure(result, "contour")
    ax = fig.axes[0]
    max_um = result.metrics["max_contour_error_mm"] * 1000.0
    assert f"max {max_um:.1f} µm" in ax.get_title()
    (lc,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    # the colours are the exact profile: its largest value is the metrics key, not the first-order one
    assert float(np.max(lc.get_array())) == pytest.approx(max_um, rel=1e-12)
    assert lc.get_clim()[1] == pytest.approx(max_um, rel=1e-12)
    profile = result.report.measures.contour  # the independent source: the profile's own maximum
    assert float(profile.error_mm.max()) * 1000.0 == pytest.approx(max_um, rel=1e-12)


def test_long_run_feed_is_an_envelope_keeping_the_extremes(long_run):
    fig = run_figures.figure(long_run, "feed")
    n = long_run.trajectory.s_mm.size
    assert n > pixel_columns(fig)
    ax, strip = fig.axes  # the feed and the binding-limit strip
    (band,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
    y = np.concatenate([p.vertices[:, 1] for p in band.get_paths()])
    feed = per_s_to_per_min(long_run.trajectory.feed_mm_s)
    assert y.max() == pytest.approx(feed.max(), rel=1e-12)  # the fastest cycle survives
    assert y.min() == pytest.approx(feed.min(), abs=1e-9)
    assert not any(isinstance(c, LineCollection) for c in ax.collections)  # no overplotted line
    assert len(strip.patches) == pixel_columns(fig)  # one bar per column (none empty on a connected path)
    mean_line = [ln for ln in ax.get_lines() if ln.get_label() == "feed: time mean per column"]
    assert len(mean_line) == 1


def test_short_run_feed_is_a_coloured_line(short_run):
    fig = run_figures.figure(short_run, "feed")
    assert short_run.trajectory.s_mm.size <= pixel_columns(fig)
    assert len(fig.axes) == 1
    assert any(isinstance(c, LineCollection) for c in fig.axes[0].collections)


def test_cycle_progress_counts_every_ipo_cycle_to_the_total():
    calls = []
    result = simulate("programs/testpiece_linear.mpf", "kx10", cycle_progress=lambda d, t: calls.append((d, t)))
    totals = {t for _, t in calls}
    assert len(totals) == 1  # the total is known before the loop and does not change
    done = [d for d, _ in calls]
    assert done == sorted(done) and done[-1] == totals.pop() == result.report.ipo_cycles
