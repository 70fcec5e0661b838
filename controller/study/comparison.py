"""Several programs side by side on one machine: ``compare([...]) -> Comparison``.

Every program is simulated (in parallel on the machine's cores when there are several:
:mod:`controller.study.pool`) and measured against **one** CAM reference, so the numbers are
comparable:

* the reference is ``reference`` (an NC program whose programmed points are the CAM polyline,
  or a CSV of points ``x_mm,y_mm,z_mm``), or by default the **first** program's programmed
  points (run the original first, then its compensated variants);
* ``Er`` of each program is its controller path against that reference;
* ``E`` (compensation change, the paper's definition) of each program is its controller path
  against the first program's controller path;
* the following/contour and total errors, slowdown and surface proxies come from
  :func:`controller.simulate.simulate`.

The workers return only a light digest (metrics and decimated curves), never the IPO arrays.
The figures of a comparison are drawn by :mod:`controller.study.comparison_figures`.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from controller.analysis import Curve, compensation_change, deviation_profile
from controller.analysis.decimate import minmax_indices
from controller.analysis.tables import comparison_table
from controller.errors import CncError
from controller.nc import MachineFrame, read_program
from controller.path import PathSettings, build_path
from controller.analysis.run_report import cam_points, reference_step_mm
from controller.simulate import simulate
from controller.study.pool import process_pool, worker_count
from machine_models import load_machine

#: Metrics shown in the comparison table, in order (metrics.json keys).
TABLE_KEYS = (
    "cycle_time_s", "nominal_time_s", "slowdown", "time_share_below_50pct", "time_share_below_90pct",
    "feed_dips", "max_er_error_mm", "rms_er_error_mm", "p95_er_error_mm", "max_e_change_mm", "rms_e_change_mm",
    "max_contour_error_mm", "rms_contour_error_mm", "p95_contour_error_mm", "max_following_error_mm",
    "max_total_error_mm", "rms_total_error_mm", "cruise_feed_cv", "axis_acc_rms_mm_s2", "axis_jerk_rms_mm_s3",
    "acc_sign_changes",
    "curvature_jumps", "tangent_breaks", "blocks", "path_length_mm", "limit_violations",
)
DIGEST_BINS = 4000


@dataclass(frozen=True, eq=False)
class RunDigest:
    """What a comparison keeps of one run (picklable, small)."""

    name: str
    metrics: dict[str, Any]
    path_s_mm: np.ndarray  # (M,) controller path samples
    path_pos_mm: np.ndarray  # (M, 3)
    path_line: np.ndarray  # (M,)
    er: Any  # ErrorProfile of Er against the common reference
    feed: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # s, feed, programmed feed, binding (decimated)


@dataclass(frozen=True, eq=False)
class Comparison:
    """The result of :func:`compare`: ``rows`` (one per metric, a column per program)."""

    names: tuple[str, ...]
    runs: tuple[RunDigest, ...]
    rows: list[dict[str, Any]]
    reference: str
    e_profiles: tuple[Any, ...]  # E of runs[1:] against runs[0]
    cam_mm: np.ndarray | None = None  # (K, 3) the CAM reference points

    def metrics(self) -> list[dict[str, Any]]:
        """One metrics object per program (the keys of metrics.json, plus E)."""
        return [dict(run.metrics, program=run.name) for run in self.runs]


def read_reference(reference: str | os.PathLike, machine=None) -> tuple[np.ndarray, np.ndarray]:
    """CAM reference polyline from an NC program (its programmed points) or a CSV of points.

    An NC program is read in the frame of ``machine`` (a MachineModel: its work offsets, as the
    simulations are; default none, program coordinates).  A CSV has a header row with ``x_mm,y_mm,z_mm`` (and optionally ``line``) and at least two
    rows of finite numbers; anything else is a :class:`CncError` naming the file, row and column.
    """
    path = FilePath(reference)
    if not path.is_file():
        raise CncError(f"{reference}: no such reference file")
    if path.suffix.lower() == ".csv":
        return _reference_csv(path)
    frame = None if machine is None else MachineFrame.from_setup(machine.setup)
    prog = read_program(path, frame=frame)
    return cam_points(prog, build_path(prog.blocks, PathSettings()))


def _reference_csv(path: FilePath) -> tuple[np.ndarray, np.ndarray]:
    try:
        with open(path, newline="", encoding="utf-8", errors="replace") as fh:
            rows = list(csv.reader(fh))
    except (OSError, csv.Error) as exc:
        raise CncError(f"{path}: cannot read the reference CSV ({exc})") from None
    need = ("x_mm", "y_mm", "z_mm")
    header = [h.strip() for h in rows[0]] if rows else []
    if not set(need) <= set(header):
        raise CncError(f"{path}:1: a reference CSV needs a header with the columns x_mm,y_mm,z_mm"
                       f"{' (found ' + ','.join(header)[:80] + ')' if header else ' (the file is empty)'}")
    columns = [header.index(k) for k in need] + ([header.index("line")] if "line" in header else [])
    values = []
    for row_no, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        numbers = []
        for col in columns:
            cell = row[col].strip() if col < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                value = float("nan")
            if not math.isfinite(value):
                raise CncError(f"{path}:{row_no}:{col + 1}: {header[col]} must be a finite number, not {cell[:40]!r}")
            numbers.append(value)
        values.append(numbers)
    if len(values) < 2:
        raise CncError(f"{path}: a reference CSV needs at least two points, found {len(values)}")
    data = np.array(values)
    lines = data[:, 3].astype(np.int64) if data.shape[1] > 3 else np.arange(len(data)) + 2
    return data[:, :3], lines


def _digest(args) -> RunDigest:
    program, machine, overrides, cam, name = args
    result = simulate(program, machine, overrides=overrides, cam=cam)
    path = result.path
    s = path.sample_s(reference_step_mm(path.length_mm))
    pos = path.evaluate(s, 0)[0]
    lines = path.line_at(s)
    er = result.report.measures.interpolation
    if er is None:
        er = deviation_profile(Curve.from_samples(s, pos, lines), Curve.from_points(*cam))
    traj = result.trajectory
    idx = minmax_indices(traj.feed_mm_s, DIGEST_BINS) if traj.t_s.size > 2 * DIGEST_BINS else np.arange(traj.t_s.size)
    vl = result.plan.limit
    binding = vl.reason[np.clip(np.searchsorted(vl.s_mm, traj.s_mm[idx]), 0, vl.s_mm.size - 1)]
    feed_prog = np.interp(traj.s_mm[idx], result.samples.s_mm, result.samples.feed_mm_s)
    metrics = dict(result.to_dict())
    return RunDigest(name, metrics, s, pos, lines, er, (traj.s_mm[idx], traj.feed_mm_s[idx], feed_prog, binding))


def compare(
    programs: Sequence[str | os.PathLike],
    machine: str = "kx10",
    *,
    overrides: Sequence[str] = (),
    reference: str | os.PathLike | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Comparison:
    """Simulate and measure several programs on one machine against one CAM reference.

    Parameters
    ----------
    programs : sequence of paths
        Two or more NC programs (the first is the baseline for E and, without ``reference``,
        the CAM reference).
    machine, overrides : machine model name/path and ``--set`` overrides, shared by all runs.
    reference : path, optional
        NC program or CSV (``x_mm,y_mm,z_mm``) of the CAM points.
    workers : int, optional
        Parallel processes (default: one per program, at most the number of cores; 1 runs
        the programs in this process).
    progress : callable, optional
        ``progress(programs_done, programs_total)`` each time a program's run is finished (in
        the order they finish).
    """
    if not programs:
        raise CncError("compare: give at least one program")
    model = load_machine(machine, overrides)  # a bad machine or override fails before any work
    cam = read_reference(reference if reference is not None else programs[0], model)
    names = _names(programs)
    jobs = [(str(p), machine, tuple(overrides), cam, n) for p, n in zip(programs, names)]
    n_workers = worker_count(workers, len(jobs))
    tell = progress or (lambda done, total: None)
    if n_workers > 1:
        with process_pool(n_workers, preload=(__name__,)) as pool:
            futures = [pool.submit(_digest, job) for job in jobs]
            for done, future in enumerate(as_completed(futures), 1):
                future.result()  # a failed run raises now (the pool then cancels the rest)
                tell(done, len(jobs))
            runs = tuple(f.result() for f in futures)
    else:
        runs = []
        for job in jobs:
            runs.append(_digest(job))
            tell(len(runs), len(jobs))
        runs = tuple(runs)
    base = Curve.from_samples(runs[0].path_s_mm, runs[0].path_pos_mm, runs[0].path_line)
    e_profiles = []
    for k, run in enumerate(runs):
        if k == 0:
            run.metrics["max_e_change_mm"] = 0.0
            run.metrics["rms_e_change_mm"] = 0.0
            continue
        e = compensation_change(base, Curve.from_samples(run.path_s_mm, run.path_pos_mm, run.path_line))
        st = e.stats()
        run.metrics["max_e_change_mm"] = float(st.max_mm)
        run.metrics["rms_e_change_mm"] = float(st.rms_mm)
        e_profiles.append(e)
    rows = comparison_table([r.metrics for r in runs], list(names), keys=list(TABLE_KEYS))
    ref_name = str(reference) if reference is not None else f"{programs[0]} (programmed points)"
    return Comparison(tuple(names), runs, rows, ref_name, tuple(e_profiles), np.asarray(cam[0]))


def _names(programs: Sequence[str | os.PathLike]) -> list[str]:
    """One distinct name per program: its file name, or the path as given where two different
    files have the same name, with " (2)", " (3)", ... for a program given more than once."""
    names = [FilePath(p).name for p in programs]
    paths: dict[str, set[str]] = {}
    for name, p in zip(names, programs):
        paths.setdefault(name, set()).add(str(p))
    names = [str(p) if len(paths[name]) > 1 else name for name, p in zip(names, programs)]
    seen: dict[str, int] = {}
    unique = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        unique.append(name if seen[name] == 1 else f"{name} ({seen[name]})")
    return unique
