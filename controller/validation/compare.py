"""A program, its measured runs and a machine model -> simulations -> measured against predicted.

    v = validate("box_op2_front.NC", ["run10.shdr.txt", "run11.shdr.txt"], "hurco_vmx24")
    v.measured_cycle_time_s, v.predicted_cycle_time_s, v.cycle_time_error_pct, v.to_dict()

What is compared (every number of ``validation.json``):

* **total**: ACTIVE -> PROGRAM_COMPLETED of each complete run against the simulated cycle time of
  that run (with its overrides replayed, :mod:`controller.validation.replay`, unless
  ``replay=False``); ``measured_cycle_time_s`` and ``predicted_cycle_time_s`` are the medians over
  the complete runs, ``cycle_time_error_pct`` = 100·(predicted − measured)/measured;
* **blocks**: the program's lines grouped at the lines the log shows in *every* run (a group is
  an observed line and the unobserved lines after it, up to the next observed one; group 0 is
  the time before the first block).  Measured: the run's segment times summed per group;
  predicted: the simulation's seconds per line (:class:`~controller.validation.lines.LineTimer`)
  summed per group; both the median over the runs.  ``share_within_10pct`` is the share of the
  measured time in groups whose prediction is within 10 % of the measurement (the issue's
  criterion);
* **by category**: the measured and the predicted seconds per line split by the same line rule
  (:mod:`controller.validation.lines`), median over the runs; the measured ``other`` also holds
  the time while the log's Block_Number was UNAVAILABLE.  When the simulation reports its own
  split (``metrics["cycle_time_by_category_s"]``), it is given too as ``model_s``.

Medians are taken per number, so the blocks' and categories' medians need not add up to the
median total.  Runs cut short are listed, never used.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controller import __version__
from controller.analysis.decimate import decimate_minmax
from controller.nc import MachineFrame, NcProgram, read_program
from controller.simulate import simulate
from controller.validation.lines import CATEGORIES, LineCategories, LineTimer, file_lines, line_categories
from controller.validation.replay import BlockOverrides, apply_overrides, block_overrides, rapid_overrides
from controller.validation.shdr import LogError, MeasuredRun, check_program_lines, find_runs, read_shdr
from machine_models import MachineModel, load_machine

#: A block's prediction counts as good within this relative error (issue 14's per-block criterion).
BLOCK_TOLERANCE = 0.10
#: Points of the predicted feed-over-time curve kept for the figures (extrema kept per bin).
FEED_CURVE_BINS = 4000

Progress = Callable[[str], None]


@dataclass(frozen=True, slots=True, eq=False)
class Prediction:
    """One simulation of the program: its cycle time, seconds per line and feed over time."""

    cycle_time_s: float
    line_s: np.ndarray
    metrics: dict[str, Any]
    feed_t_s: np.ndarray
    feed_mm_s: np.ndarray
    overrides: tuple[str, ...] = ()

    @property
    def model_categories(self) -> dict[str, float] | None:
        """The simulation's own split of the cycle time, if its metrics have one."""
        split = self.metrics.get("cycle_time_by_category_s")
        return dict(split) if isinstance(split, dict) else None


def predict(program: NcProgram, machine: MachineModel, n_lines: int, *, overrides: Sequence[str] = (),
            progress: Progress | None = None) -> Prediction:
    """Simulate ``program`` on ``machine`` (with ``overrides``) and time every line.

    Parameters
    ----------
    program : NcProgram
    machine : MachineModel
    n_lines : int
        Lines of the program file (the per-line array has n_lines + 1 entries).
    overrides : sequence of str
        ``--set`` overrides for this simulation (e.g. a replayed rapid override).
    progress : callable, optional
        Called with each simulation stage's name.
    """
    timer = LineTimer()
    # a time prediction also for a machine whose travel the program leaves (a smaller model than
    # the logged one): the excess is in the metrics' violations ("position"), not a refusal
    result = simulate(program, machine, overrides=overrides, progress=progress, on_chunk=timer, allow_travel=True)
    metrics = result.metrics
    traj = result.trajectory
    t, v = decimate_minmax(traj.t_s, traj.feed_mm_s, FEED_CURVE_BINS)
    return Prediction(float(metrics["cycle_time_s"]), timer.seconds(result.plan, n_lines), metrics,
                      np.asarray(t, dtype=float), np.asarray(v, dtype=float), tuple(overrides))


@dataclass(frozen=True, slots=True, eq=False)
class RunComparison:
    """One complete run against its simulation."""

    run: MeasuredRun
    prediction: Prediction
    overrides: BlockOverrides | None
    measured_line_s: np.ndarray

    @property
    def measured_s(self) -> float:
        return self.run.total_s

    @property
    def predicted_s(self) -> float:
        return self.prediction.cycle_time_s

    @property
    def replayed(self) -> bool:
        return self.overrides is not None and not self.overrides.identity


def _pct(predicted: float, measured: float) -> float:
    return 100.0 * (predicted - measured) / measured if measured > 0 else float("nan")


@dataclass(frozen=True, slots=True, eq=False)
class Validation:
    """Measured against predicted for one program (see the module docstring)."""

    program: str
    machine: MachineModel
    logs: tuple[str, ...]
    runs: tuple[MeasuredRun, ...]
    compared: tuple[RunComparison, ...]
    categories: LineCategories
    group_start: np.ndarray
    group_measured_s: np.ndarray  # (runs, groups)
    group_predicted_s: np.ndarray  # (runs, groups)
    replay: bool
    warnings: tuple[str, ...] = field(default=())

    # -- totals -----------------------------------------------------------------------------
    @property
    def measured_cycle_time_s(self) -> float:
        return float(np.median([c.measured_s for c in self.compared]))

    @property
    def predicted_cycle_time_s(self) -> float:
        return float(np.median([c.predicted_s for c in self.compared]))

    @property
    def cycle_time_error_pct(self) -> float:
        return _pct(self.predicted_cycle_time_s, self.measured_cycle_time_s)

    # -- blocks -----------------------------------------------------------------------------
    @property
    def group_end(self) -> np.ndarray:
        """Last line of each group (inclusive)."""
        return np.append(self.group_start[1:] - 1, self.categories.n_lines)

    def block_rows(self) -> list[dict[str, Any]]:
        """One dict per line group: first and last line, category of the first line, median s, error."""
        measured = np.median(self.group_measured_s, axis=0)
        predicted = np.median(self.group_predicted_s, axis=0)
        names = self.categories.names()
        return [{"line": int(a), "last_line": int(b), "category": names[a], "measured_s": float(m),
                 "predicted_s": float(p), "error_pct": _pct(float(p), float(m))}
                for a, b, m, p in zip(self.group_start.tolist(), self.group_end.tolist(), measured, predicted)]

    @property
    def share_within_10pct(self) -> float:
        """Share of the measured time in groups predicted within :data:`BLOCK_TOLERANCE`."""
        measured = np.median(self.group_measured_s, axis=0)
        predicted = np.median(self.group_predicted_s, axis=0)
        good = np.abs(predicted - measured) <= BLOCK_TOLERANCE * measured
        total = float(measured.sum())
        return float(measured[good].sum()) / total if total > 0 else float("nan")

    # -- categories -------------------------------------------------------------------------
    def by_category(self) -> dict[str, dict[str, float]]:
        """``{category: {"measured_s", "predicted_s"[, "model_s"]}}``, medians over the runs."""
        measured, predicted, model = [], [], []
        for c in self.compared:
            split = self.categories.split(c.measured_line_s)
            split["other"] += c.run.unattributed_s
            measured.append(split)
            predicted.append(self.categories.split(c.prediction.line_s))
            model.append(c.prediction.model_categories)
        out = {}
        for name in CATEGORIES:
            row = {"measured_s": float(np.median([m[name] for m in measured])),
                   "predicted_s": float(np.median([p[name] for p in predicted]))}
            if all(m is not None for m in model):
                row["model_s"] = float(np.median([m.get(name, 0.0) for m in model]))
            out[name] = row
        return out

    def to_dict(self) -> dict[str, Any]:
        """``validation.json``."""
        runs = []
        used = {id(c.run): c for c in self.compared}
        for r in self.runs:
            c = used.get(id(r))
            runs.append({
                "log": r.log, "run": r.index, "start_utc": r.start_utc, "complete": r.complete,
                "end_reason": r.end_reason, "used": c is not None,
                "measured_cycle_time_s": r.total_s,
                "predicted_cycle_time_s": c.predicted_s if c else None,
                "error_pct": _pct(c.predicted_s, r.total_s) if c else None,
                "replayed": c.replayed if c else False,
                "feed_override_start_pct": float(r.feed_override.percent[0]),
                "feed_override_start_assumed": r.feed_override.assumed_start,
                "feed_override_changes": r.feed_override.changes,
                "rapid_override_start_pct": float(r.rapid_override.percent[0]),
                "rapid_override_changes": r.rapid_override.changes,
                "pauses_s": float(sum(b - a for a, b, _ in r.pauses)),
                "unattributed_s": r.unattributed_s,
                "sample_period_s": r.sample_period_s,
                "skipped_log_lines": r.skipped_lines,
            })
        blocks = self.block_rows()
        return {
            "program": self.program, "machine": self.machine.name, "vcnc_version": __version__,
            "logs": list(self.logs), "override_replay": self.replay,
            "measured_cycle_time_s": self.measured_cycle_time_s,
            "predicted_cycle_time_s": self.predicted_cycle_time_s,
            "cycle_time_error_pct": self.cycle_time_error_pct,
            "runs_used": len(self.compared),
            "by_category": self.by_category(),
            "share_within_10pct": self.share_within_10pct,
            "block_tolerance": BLOCK_TOLERANCE,
            "block_groups": len(blocks),
            "blocks": blocks,
            "runs": runs,
            "warnings": list(self.warnings),
        }


def read_measured_runs(logs: Sequence[str | Path], program_file: str, n_lines: int) -> tuple[MeasuredRun, ...]:
    """Every run of every log, each checked against the program's line count.

    Raises
    ------
    LogError
        A log without a run, or with block numbers beyond the program's lines.
    """
    runs: list[MeasuredRun] = []
    for path in logs:
        for run in find_runs(read_shdr(path)):
            check_program_lines(run, n_lines, program_file)
            runs.append(run)
    return tuple(runs)


def group_starts(runs: Sequence[MeasuredRun], n_lines: int) -> np.ndarray:
    """First line of each group: 0 and every line ≥ 1 the log shows in every run, sorted."""
    common: set[int] | None = None
    for r in runs:
        shown = {int(x) for x in r.segment_line.tolist() if 1 <= x <= n_lines}
        common = shown if common is None else common & shown
    return np.array(sorted({0} | (common or set())), dtype=np.int64)


def _load(machine: str | Path | MachineModel, overrides: Sequence[str]) -> MachineModel:
    if isinstance(machine, MachineModel):
        return machine.with_overrides(overrides) if overrides else machine
    return load_machine(machine, overrides)


def validate(program: str | Path, logs: Sequence[str | Path], machine: str | Path | MachineModel = "kx10", *,
             overrides: Sequence[str] = (), replay: bool = True, dialect: str | None = None,
             progress: Progress | None = None) -> Validation:
    """Compare the measured runs in ``logs`` with vcnc's prediction for ``program`` (module docstring).

    Parameters
    ----------
    program : path
        The NC program the logs are of.
    logs : sequence of paths
        SHDR logs (each may hold several runs).
    machine : name, path or MachineModel
        With ``overrides`` (``--set`` texts).
    replay : bool
        Replay each run's feed/rapid override changes (default); False simulates the program as written.
    progress : callable, optional
        Called with ``"run label: stage"`` as the simulations go.

    Raises
    ------
    LogError
        A log that does not belong to the program, or no complete run.
    CncError
        Bad program or machine model.
    """
    mach = _load(machine, overrides)
    text = file_lines(program)
    n_lines = len(text)
    prog = read_program(program, dialect=dialect, start_mm=tuple(mach.start_mm),
                        frame=MachineFrame.from_setup(mach.setup))
    runs = read_measured_runs(logs, str(program), n_lines)
    complete = [r for r in runs if r.complete]
    if not complete:
        cut = "; ".join(f"{r.label}: {r.end_reason}" for r in runs)
        raise LogError(str(logs[0]) if len(logs) == 1 else ", ".join(map(str, logs)),
                       f"no complete run (ACTIVE ... PROGRAM_COMPLETED) to compare with: {cut}")
    categories = line_categories(prog, text)
    starts = group_starts(complete, n_lines)
    machine_dict = mach.to_dict()
    say = progress or (lambda stage: None)
    cache: dict[Any, Prediction] = {}
    compared, warnings = [], []
    for r in complete:
        ov = block_overrides(prog, r) if replay else None
        key = "as written" if ov is None or ov.identity else ov.key()
        if key not in cache:
            extra = tuple(rapid_overrides(machine_dict, ov.rapid)) if ov is not None else ()
            run_prog = apply_overrides(prog, ov) if ov is not None and not ov.identity else prog
            label = "program as written" if key == "as written" else f"{r.label} (overrides replayed)"
            cache[key] = predict(run_prog, mach, n_lines, overrides=extra,
                                 progress=lambda stage, label=label: say(f"{label}: {stage}"))
        if ov is not None:
            warnings.extend(ov.warnings())
        compared.append(RunComparison(r, cache[key], ov, r.line_seconds(n_lines)))
    for r in runs:
        if not r.complete:
            warnings.append(f"{r.label}: run cut short ({r.end_reason}), {r.total_s:.2f} s: not used")
    measured = np.array([np.add.reduceat(c.measured_line_s, starts) for c in compared])
    predicted = np.array([np.add.reduceat(c.prediction.line_s, starts) for c in compared])
    return Validation(str(program), mach, tuple(map(str, logs)), runs, tuple(compared), categories, starts,
                      measured, predicted, replay, tuple(warnings))
