"""Validation -> figures: measured against predicted time along the program, and feed over time.

Each function returns a new ``matplotlib.figure.Figure`` with its own Agg canvas (no pyplot),
like :mod:`controller.analysis.plots`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from controller.analysis.plots import new_figure
from controller.units import per_s_to_per_min
from controller.validation.compare import Validation

MEASURED_COLOUR = "#1f77b4"
PREDICTED_COLOUR = "#d62728"


def cumulative_time_figure(v: Validation) -> Figure:
    """Cumulative time (s) at the end of each line group, measured (median per group, and every
    run) against predicted, over the NC line; below, the difference predicted − measured."""
    fig = new_figure(10.0, 6.0)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    end = v.group_end
    x = np.concatenate([[0], end])
    for k in range(len(v.compared)):
        top.plot(x, np.concatenate([[0.0], np.cumsum(v.group_measured_s[k])]), color=MEASURED_COLOUR,
                 lw=0.6, alpha=0.35)
    measured = np.concatenate([[0.0], np.cumsum(np.median(v.group_measured_s, axis=0))])
    predicted = np.concatenate([[0.0], np.cumsum(np.median(v.group_predicted_s, axis=0))])
    top.plot(x, measured, color=MEASURED_COLOUR, lw=1.6, label=f"measured (median of {len(v.compared)} runs)")
    top.plot(x, predicted, color=PREDICTED_COLOUR, lw=1.6, label=f"predicted ({v.machine.name})")
    top.set_ylabel("cumulative time (s)")
    top.set_title(f"{Path(v.program).name}: {v.measured_cycle_time_s:.2f} s measured, {v.predicted_cycle_time_s:.2f} s "
                  f"predicted ({v.cycle_time_error_pct:+.1f} %)", fontsize=10)
    top.legend(loc="upper left")
    top.grid(alpha=0.3)
    bottom.plot(x, predicted - measured, color="#444444", lw=1.0)
    bottom.axhline(0.0, color="#999999", lw=0.6)
    bottom.set_ylabel("predicted − measured (s)")
    bottom.set_xlabel("NC line")
    bottom.grid(alpha=0.3)
    return fig


def feed_time_figure(v: Validation) -> Figure:
    """The log's Feed_Rate of each run over the time since ACTIVE, and the predicted path feed
    (set-points) of each distinct simulation, drawn in mm/min (the unit of every vcnc figure)."""
    fig = new_figure(10.0, 4.5)
    ax = fig.subplots()
    for k, c in enumerate(v.compared):
        # the log reports Feed_Rate when it changes: the value holds until the next observation
        ax.plot(c.run.feed_rate_t_s, per_s_to_per_min(c.run.feed_rate_mm_s), color=MEASURED_COLOUR, lw=0.7, drawstyle="steps-post",
                alpha=0.8 if k == 0 else 0.35, label="measured Feed_Rate" if k == 0 else None)
    seen = set()
    for c in v.compared:
        if id(c.prediction) in seen:
            continue
        seen.add(id(c.prediction))
        ax.plot(c.prediction.feed_t_s, per_s_to_per_min(c.prediction.feed_mm_s), color=PREDICTED_COLOUR, lw=0.7, alpha=0.8,
                label="predicted feed" if len(seen) == 1 else None)
    ax.set_xlabel("time since ACTIVE (s)")
    ax.set_ylabel("path feed (mm/min)")
    ax.set_title(f"{Path(v.program).name} on {v.machine.name}", fontsize=10)
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    return fig


def figures(v: Validation) -> dict[str, Figure]:
    """``{"cumulative_time": …, "feed_time": …}`` (file stems of ``vcnc validate --out``)."""
    return {"cumulative_time": cumulative_time_figure(v), "feed_time": feed_time_figure(v)}
