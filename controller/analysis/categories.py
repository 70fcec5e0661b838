"""Where the cycle time goes: ``cycle_time_by_category_s`` of ``metrics.json``.

Every IPO cycle of the run is one row of the set-point stream
(:class:`~controller.ipo.setpoints.SetpointStream`), and every row after the first stands for
the cycle that ends at it, T seconds.  A row is

* **held** (a hold of the machine cycle, :func:`controller.ipo.setpoints.dwells`): it counts
  for its hold's category, "dwell" (G4 and the cycles' P), "tool_change", "spindle" (run-up
  waits, M5, tapping reversal) or "other" (M0/M1 stops, coolant, program start and end);
* a **plan** row: "rapid" if the path element at its s is a G0, else "feed" (a row at rest
  between moves counts for the element it is on).

So the categories add up to (rows − 1)·T = ``cycle_time_s`` (to rounding).  The plan rows are
counted without visiting them: s(t) never decreases, so the rows of each run of rapid or
feed elements are those between the first plan rows at or after the run's ends (a bisection
on the plan, :meth:`~controller.ipo.setpoints.SetpointStream.first_plan_row_at_or_after`),
and the held rows are the holds' cycles.
"""

from __future__ import annotations

import numpy as np

from controller.ipo.setpoints import SetpointStream, dwells, path_position
from controller.path import Path
from controller.path.events import CATEGORIES
from controller.planner import FeedPlan


def time_by_category(path: Path, plan: FeedPlan, ipo_cycle_s: float) -> dict[str, float]:
    """Seconds of the run per category (:data:`~controller.path.events.CATEGORIES`, in that
    order), from the rows of the set-point stream of ``plan`` on ``path`` with the path's
    holds, IPO cycle ``ipo_cycle_s`` s (the stream ``simulate`` runs)."""
    rows = dict.fromkeys(CATEGORIES, 0)
    for hold in dwells(path.events, ipo_cycle_s):  # the stream's holds (each after its row: never row 0)
        rows[hold.category] += max(int(hold.cycles), 0)
    stream = SetpointStream(plan, path_position(path), ipo_cycle_s)  # its plan rows are the run's
    rapid = np.asarray(path.element_table.rapid, bool)
    if rapid.size:
        starts = np.asarray(path.element_table.s_start_mm, float)
        change = np.flatnonzero(rapid[1:] != rapid[:-1]) + 1  # first element of each run after the first
        run_rapid = np.concatenate([[rapid[0]], rapid[change]])
        first_row = np.concatenate([[0], stream.first_plan_row_at_or_after(starts[change]), [stream.n_plan]])
        counts = np.diff(first_row)
        counts[0] -= 1  # row 0 (t = 0) ends no cycle
        rows["rapid"] += int(counts[run_rapid].sum())
        rows["feed"] += int(counts[~run_rapid].sum())
    else:
        rows["feed"] += stream.n_plan - 1
    return {name: count * stream.cycle_s for name, count in rows.items()}
