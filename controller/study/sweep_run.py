"""Study stage 2: a :class:`~controller.study.sweep_spec.Sweep` -> one :class:`PointResult` per point.

Each point is a whole run, in a worker::

    machine  = machine_from_dict(base machine, point's overrides)
    program  = compensate_program(program, ε, machine)     only with compensation.tolerance
    metrics  = simulate(program, machine).metrics           every top-level number kept

Workers return that small dict (never the arrays).  The main process writes each result to
``DIR/cache/<key>.json`` as soon as it arrives (temporary file + rename), so a sweep that is
killed loses only the points in flight; the next run with the same ``DIR`` reads the finished
ones back instead of recomputing them.  Three executors run the same function:

- ``workers == 1``: in this process, one point after the other;
- the local process pool of :mod:`controller.study.pool` (the default, one worker per core);
- an existing Dask distributed cluster (``scheduler="tcp://host:port"``; Dask imported only then).

The cache key (:func:`~controller.study.sweep_spec.point_key`) is the sha256 of the program bytes, the
base machine model dict, the point's parameters, the planner step, the vcnc version and a
fingerprint of vcnc's source files, so a result is reused only for the very same computation.

A point that raises is a result, not the end of the sweep: a :class:`CncError` gives status
``"error"`` (the user's problem, e.g. a combination the machine loader refuses), any other
exception ``"crash"`` (a vcnc bug, traceback kept in the cache file).  Both are cached: they are
deterministic.  A point whose worker died (killed process, lost Dask worker) or runs other vcnc
code (a Dask worker with another version) is ``"lost"`` and not cached, so the next run retries it.

Determinism: a result holds only what ``simulate`` computed from the program, the machine and
the parameters (no wall-clock, no random state); rows are in grid order whatever the order in
which the points finished, so the pool, Dask and a rerun from the cache give equal tables.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import traceback
import warnings
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controller import __version__
from controller.compensation import compensate_program
from controller.errors import CncError
from controller.io import atomic_write_text
from controller.nc import MachineFrame, read_program
from controller.simulate import simulate
from controller.study.pool import process_pool, worker_count
from controller.study.sweep_spec import Point, Sweep, code_fingerprint, label
from machine_models import machine_from_dict

#: Statuses of a point: simulated, refused (CncError), vcnc bug, worker lost (retried next run).
OK, ERROR, CRASH, LOST = "ok", "error", "crash", "lost"
#: Pool tasks in flight per worker (enough to keep every core busy, few to lose on a kill).
IN_FLIGHT_PER_WORKER = 2
#: The pool loop calls ``tick`` at least this often while it waits for results, s.
TICK_S = 0.5
#: How long to wait for a Dask scheduler, s.
DASK_CONNECT_TIMEOUT_S = 10
DASK_HINT = "pip install 'vcnc[dask]'"
#: Distinct warning texts kept per point (in its cache file).
MAX_WARNINGS = 5


@dataclass(frozen=True, slots=True)
class PointResult:
    """The outcome of one point.

    Attributes
    ----------
    index : int
        Grid index (rows are sorted by it).
    values : tuple of (name, value)
        The point's parameters, in ``--param`` order.
    key : str
        Cache key (``DIR/cache/<key>.json``).
    status : str
        ``"ok"``, ``"error"`` (CncError), ``"crash"`` (other exception) or ``"lost"`` (worker died).
    metrics : dict
        Every top-level number of ``simulate``'s metrics (non-finite values as None), plus
        ``compensation_unresolved`` when compensated; empty unless ``status == "ok"``.
    error : str
        The message of a failed point ("" when ok).
    warnings : tuple of str
        The first distinct Python warnings raised while the point ran (``file:line: Category: text``).
    warning_count : int
        How many warnings were raised in all.
    reused : bool
        Read back from the cache rather than computed in this run (not part of the tables).
    """

    index: int
    values: tuple[tuple[str, Any], ...]
    key: str
    status: str
    metrics: dict = field(default_factory=dict)
    error: str = ""
    warnings: tuple[str, ...] = ()
    warning_count: int = 0
    reused: bool = field(default=False, compare=False)

    @property
    def ok(self) -> bool:
        """Simulated (status ``"ok"``)."""
        return self.status == OK

    def label(self) -> str:
        """Short text of the parameters: ``tolerance=0.01 lookahead_blocks=50``."""
        return label(self.values)


@dataclass(frozen=True, slots=True, eq=False)
class SweepResult:
    """All points of a sweep, in grid order; ``computed`` points were run by this call (lost ones
    included), ``reused`` ones read back from the cache."""

    sweep: Sweep
    points: tuple[PointResult, ...]
    computed: int
    reused: int

    @property
    def failed(self) -> tuple[PointResult, ...]:
        """The points that are not ``ok``, in grid order."""
        return tuple(p for p in self.points if not p.ok)


# --------------------------------------------------------------------------------------
# One point (runs in a worker)
# --------------------------------------------------------------------------------------


def numeric_metrics(metrics: dict[str, Any]) -> dict[str, float | int | None]:
    """The top-level numbers of a metrics dict (bools as 0/1, NaN and ±inf as None)."""
    out: dict[str, float | int | None] = {}
    for name, value in metrics.items():
        if isinstance(value, bool):
            out[name] = int(value)
        elif isinstance(value, int):
            out[name] = value
        elif isinstance(value, float):
            out[name] = value if math.isfinite(value) else None
    return out


def evaluate_point(sweep: Sweep, point: Point) -> dict[str, Any]:
    """Compensate (if asked) and simulate one point; never raises for a point's own failure.

    Python warnings raised on the way (numpy RuntimeWarnings, ...) are kept with the result
    instead of being printed over the progress bar: the first few distinct ones, with their
    count.

    Returns
    -------
    dict
        ``{"status", "metrics", "error", "traceback", "warnings"}``, JSON-able and small.
    """
    if sweep.code_fingerprint and sweep.code_fingerprint != code_fingerprint():
        return _lost(RuntimeError("this worker runs other vcnc code than the process that planned the sweep "
                                  f"(source fingerprint {code_fingerprint()[:12]} != {sweep.code_fingerprint[:12]})"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            outcome = {"status": OK, "metrics": _run_point(sweep, point), "error": "", "traceback": ""}
        except CncError as exc:
            outcome = {"status": ERROR, "metrics": {}, "error": exc.render(), "traceback": ""}
        except Exception as exc:  # a vcnc bug: recorded with its traceback, the sweep goes on
            outcome = {"status": CRASH, "metrics": {}, "error": f"internal error: {type(exc).__name__}: {exc}",
                       "traceback": traceback.format_exc()}
    texts = [f"{Path(w.filename).name}:{w.lineno}: {w.category.__name__}: {w.message}" for w in caught]
    outcome["warnings"] = list(dict.fromkeys(texts))[:MAX_WARNINGS]
    outcome["warning_count"] = len(texts)
    return outcome


def _run_point(sweep: Sweep, point: Point) -> dict[str, Any]:
    machine = machine_from_dict(sweep.machine, sweep.machine_source, point.overrides)
    name = sweep.program_file
    extra: dict[str, Any] = {}
    data = sweep.program_bytes
    if point.tolerance_mm is not None:
        data, extra = _compensated(sweep, point.tolerance_mm, machine)
    program = read_program(name, text=data.decode("latin-1"), start_mm=tuple(machine.start_mm),
                           frame=MachineFrame.from_setup(machine.setup))  # as simulate() reads a file
    result = simulate(program, machine, step_mm=sweep.step_mm)
    return {**numeric_metrics(result.metrics), **extra}


def _compensated(sweep: Sweep, tolerance_mm: float, machine) -> tuple[bytes, dict[str, Any]]:
    """The compensated program (bytes) and its counts; the compensation reads a file, so the
    program is written to a private temporary folder under its own name."""
    name = Path(sweep.program_file).name
    with tempfile.TemporaryDirectory(prefix="vcnc-sweep-") as folder:
        copy = Path(folder) / name
        copy.write_bytes(sweep.program_bytes)
        try:
            result = compensate_program(copy, tolerance_mm, machine, measure=False)
        except CncError as exc:
            raise _Renamed(exc.render().replace(str(copy), sweep.program_file)) from None
    return result.output, {"compensation_unresolved": len(result.unresolved)}


class _Renamed(CncError):
    """A CncError whose rendered text names the program as the user gave it."""

    def __init__(self, text: str):
        super().__init__(text)
        self.text = text

    def render(self) -> str:
        return self.text


# Pool workers receive the sweep once (initializer), then only points.
_WORKER_SWEEP: Sweep | None = None


def _init_worker(sweep: Sweep) -> None:
    """Keep the sweep in the worker (the pool's initializer)."""
    global _WORKER_SWEEP
    _WORKER_SWEEP = sweep


def _evaluate_in_worker(point: Point) -> dict[str, Any]:
    assert _WORKER_SWEEP is not None, "pool worker without its sweep"
    return evaluate_point(_WORKER_SWEEP, point)


# --------------------------------------------------------------------------------------
# The cache
# --------------------------------------------------------------------------------------


class PointCache:
    """``DIR/cache/<key>.json``: one finished point per file, written atomically.

    A file holds the point's outcome and, for people reading it, the program, the parameters
    and the vcnc version.  A file that cannot be read back or whose key differs is ignored
    (the point is recomputed and the file replaced).
    """

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)

    def path(self, key: str) -> Path:
        """The cache file of a key."""
        return self.folder / f"{key}.json"

    def load(self, point: Point) -> dict[str, Any] | None:
        """The finished point's outcome, or None (no file, unreadable, another key, lost)."""
        try:
            doc = json.loads(self.path(point.key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(doc, dict) or doc.get("key") != point.key or doc.get("status") not in (OK, ERROR, CRASH):
            return None
        return doc

    def store(self, sweep: Sweep, point: Point, outcome: dict[str, Any]) -> None:
        """Write the point's outcome (atomically), with the program, parameters and version."""
        self.folder.mkdir(parents=True, exist_ok=True)
        doc = {"key": point.key, "vcnc_version": __version__, "code_fingerprint": sweep.code_fingerprint,
               "program": sweep.program_file,
               "program_sha256": sweep.program_sha256, "machine": sweep.machine_source,
               "parameters": point.params, **outcome}
        atomic_write_text(self.path(point.key), json.dumps(doc, indent=1, allow_nan=False) + "\n")


# --------------------------------------------------------------------------------------
# Running a sweep
# --------------------------------------------------------------------------------------

OnResult = Callable[[Point, dict[str, Any]], None]


def run_sweep(sweep: Sweep, out_dir: str | os.PathLike, *, workers: int | None = None,
              scheduler: str | None = None, fresh: bool = False,
              progress: Callable[[PointResult], None] | None = None,
              tick: Callable[[], None] | None = None) -> SweepResult:
    """Run every point of a sweep not yet in ``out_dir/cache``; return all of them in grid order.

    Parameters
    ----------
    sweep : Sweep
        From :func:`~controller.study.sweep_spec.plan_sweep`.
    out_dir : path
        Results folder; finished points go to ``out_dir/cache/<key>.json`` as they finish.
    workers : int, optional
        Local pool size (default: the cores this process may use); 1 runs the points in this
        process.  Not used with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``): run the points there.
    fresh : bool
        Recompute every point (the cache files are replaced).
    progress : callable, optional
        Called with each finished (or reused) point.
    tick : callable, optional
        Called every ``TICK_S`` or so while the local pool is busy (to redraw a progress bar
        that has no thread of its own: pool workers are forked only from a single-threaded
        process, see :func:`controller.study.pool.pool_context`).

    Raises
    ------
    CncError
        ``scheduler`` given but Dask not installed (``pip install 'vcnc[dask]'``), or no
        scheduler at that address.
    """
    cache = PointCache(Path(out_dir) / "cache")
    say = progress or (lambda result: None)
    results: dict[int, PointResult] = {}
    todo = []
    for point in sweep.points:
        doc = None if fresh else cache.load(point)
        if doc is None:
            todo.append(point)
            continue
        results[point.index] = _result(point, doc, reused=True)
        say(results[point.index])

    def on_result(point: Point, outcome: dict[str, Any]) -> None:
        if outcome["status"] != LOST:
            cache.store(sweep, point, outcome)
        results[point.index] = _result(point, outcome, reused=False)
        say(results[point.index])

    if todo:
        n_workers = worker_count(workers, len(todo))
        if scheduler is not None:
            _run_dask(sweep, todo, scheduler, on_result)
        elif n_workers == 1:
            for point in todo:
                on_result(point, evaluate_point(sweep, point))
        else:
            _run_pool(sweep, todo, n_workers, on_result, tick or (lambda: None))
    ordered = tuple(results[p.index] for p in sweep.points)
    return SweepResult(sweep, ordered, len(todo), len(sweep.points) - len(todo))


def _result(point: Point, doc: dict[str, Any], reused: bool) -> PointResult:
    return PointResult(point.index, point.values, point.key, doc["status"], dict(doc.get("metrics") or {}),
                       doc.get("error", ""), tuple(doc.get("warnings", ())), int(doc.get("warning_count", 0)), reused)


def _lost(exc: BaseException) -> dict[str, Any]:
    return {"status": LOST, "metrics": {}, "traceback": "", "warnings": [], "warning_count": 0,
            "error": f"worker lost ({type(exc).__name__}: {exc}); rerun the sweep to retry this point"}


def _run_pool(sweep: Sweep, points: list[Point], workers: int, on_result: OnResult,
              tick: Callable[[], None]) -> None:
    """A few points in flight per worker; each result handed over as soon as it is done."""
    queue = iter(points)
    pending: dict[Future, Point] = {}
    with process_pool(workers, initializer=_init_worker, initargs=(sweep,), preload=(__name__,)) as pool:
        broken = _fill(pool, queue, pending, workers * IN_FLIGHT_PER_WORKER)
        while pending:
            done, _ = wait(pending, timeout=TICK_S, return_when=FIRST_COMPLETED)
            tick()
            for future in sorted(done, key=lambda f: pending[f].index):
                point = pending.pop(future)
                try:
                    on_result(point, future.result())
                except Exception as exc:  # the worker process died (BrokenProcessPool)
                    broken = exc
                    on_result(point, _lost(exc))
            if broken is None:
                broken = _fill(pool, queue, pending, workers * IN_FLIGHT_PER_WORKER)
        if broken is not None:
            for point in queue:
                on_result(point, _lost(broken))


def _fill(pool: ProcessPoolExecutor, queue: Iterable[Point], pending: dict, limit: int) -> BaseException | None:
    while len(pending) < limit:
        point = next(queue, None)
        if point is None:
            return None
        try:
            pending[pool.submit(_evaluate_in_worker, point)] = point
        except Exception as exc:  # BrokenProcessPool: a worker died earlier
            return exc
    return None


def _run_dask(sweep: Sweep, points: list[Point], address: str, on_result: OnResult) -> None:
    """Submit every point to an existing Dask cluster; the sweep is scattered to the workers once."""
    try:  # an optional dependency (vcnc[dask]), and a slow import: only when a scheduler is given
        import distributed
    except ImportError:
        raise CncError(f"--scheduler {address}: Dask is not installed: {DASK_HINT}") from None
    try:
        client = distributed.Client(address, timeout=DASK_CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise CncError(f"--scheduler {address}: cannot reach a Dask scheduler there ({exc})") from None
    try:
        shared = client.scatter(sweep, broadcast=True, hash=False)
        futures = {client.submit(evaluate_point, shared, p, key=f"vcnc-point-{p.key}"): p for p in points}
        for future in distributed.as_completed(list(futures), loop=client.loop):
            point = futures[future]
            try:
                outcome = future.result()
            except Exception as exc:  # KilledWorker, CancelledError, lost connection
                outcome = _lost(exc)
            on_result(point, outcome)
    finally:
        client.close()


__all__ = ["CRASH", "DASK_HINT", "ERROR", "LOST", "OK", "PointCache", "PointResult", "SweepResult",
           "evaluate_point", "numeric_metrics", "run_sweep"]
