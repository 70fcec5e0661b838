"""``vcnc sweep PROGRAM --param NAME=... [--param ...]``: a study over machine settings and ε.

Checks everything first (exit 2 on a bad parameter, exit 3 on an unwritable ``--out``, before
any simulation), then runs the points
on a local process pool (default), in this process (``--workers 1``) or on a Dask cluster
(``--scheduler``), caching each one in ``DIR/cache`` as it finishes: rerun the same command to
resume an interrupted sweep.  Writes ``DIR/sweep.csv``, ``DIR/sweep.json``, ``DIR/pareto.png``,
``DIR/param_<name>.png`` and, with ``--target-error``, ``DIR/recommendation.json``.

Exit codes: 0 every point simulated; 1 some points failed (each is in sweep.csv with its error,
the others are written as usual); 2 bad input, or no point could be simulated; 3 an output
could not be written; 130 interrupted (the finished points stay in the cache).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.table import Table

from controller.cli.console import EXIT_VIOLATIONS, OutputError, err_console, out_console, writable_folder
from controller.cli.options import DEFAULT_MACHINE, MachineOption, ProgramArgument, set_option
from controller.errors import CncError

# The studies (the simulation stack, matplotlib) and rich's progress bars are imported inside the
# functions that use them, so that `vcnc --help` and the other commands start without them.

PARAM_HELP = ("swept parameter (repeatable): NAME=START:STOP:COUNT, NAME=log:START:STOP:COUNT or NAME=V1,V2,...; "
              "NAME is a machine-model key (controller.lookahead_blocks, axes.x.max_jerk_mm_s3, ...) or "
              "compensation.tolerance (compensate the program with that ε, mm, first)")
SweepSetOption = set_option("fixed machine-model override for every point, e.g. drives.x.feedforward=false "
                            "(repeatable)")
#: How many failed points are listed on the terminal (all are in sweep.csv).
SHOWN_FAILURES = 5


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to the main ``vcnc`` app."""
    app.command("sweep")(sweep_command)


def sweep_command(
    program: ProgramArgument,
    param: Annotated[Optional[list[str]], typer.Option("--param", "-p", metavar="NAME=SPEC", help=PARAM_HELP)] = None,
    machine: MachineOption = DEFAULT_MACHINE,
    set_: SweepSetOption = None,
    samples: Annotated[Optional[int], typer.Option("--samples", metavar="N",
                                                   help="run N distinct random points of the grid")]
    = None,
    seed: Annotated[int, typer.Option("--seed", metavar="N", help="seed of --samples")] = 0,
    target_error: Annotated[Optional[float], typer.Option(
        "--target-error", metavar="MM", help="recommend the fastest point whose max error is at most this, mm")] = None,
    out: Annotated[Path, typer.Option("--out", "-o", metavar="DIR",
                                      help="results folder (and its cache/)")] = Path("vcnc-sweep"),
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786")] = None,
    workers: Annotated[Optional[int], typer.Option(
        "--workers", metavar="N", help="local pool size (default: all cores); 1 = no pool")] = None,
    fresh: Annotated[bool, typer.Option("--fresh", help="recompute every point, ignoring the cache")] = False,
) -> None:
    """Sweep machine settings and/or the compensation tolerance: cycle time vs error, Pareto front."""
    from controller.study.sweep_spec import plan_sweep

    if target_error is not None and not target_error > 0:
        raise CncError(f"--target-error {target_error:g}: must be > 0 mm")
    if workers is not None and workers < 1:
        raise CncError(f"--workers {workers}: must be at least 1")
    if scheduler is not None and "://" not in scheduler:
        raise CncError(f"--scheduler {scheduler!r}: expected an address like tcp://HOST:PORT")
    writable_folder(out)
    sweep = plan_sweep(program, machine, tuple(param or ()), overrides=tuple(set_ or ()), samples=samples, seed=seed)
    where = f"Dask scheduler {scheduler}" if scheduler else _pool_text(workers, len(sweep.points))
    if scheduler and workers is not None:
        err_console.print("note: --workers is not used with --scheduler (the cluster has its workers)", markup=False)
    out_console.print(f"{sweep.program_file}: {len(sweep.points)} of {sweep.grid_size} grid points on {where}; "
                      f"results in {out}/", markup=False)
    try:
        (out / "cache").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot create the results folder ({exc.strerror or exc})") from None
    result = _run_with_progress(sweep, out, workers, scheduler, fresh, err_console)
    from controller.study.sweep_output import write_results  # matplotlib: only once the points are done

    try:
        written = write_results(result, out, target_error_mm=target_error)
    except OSError as exc:
        raise OutputError(f"{out}: cannot write the results ({exc.strerror or exc})") from None
    _print_summary(out_console, result, written, out)
    if not any(p.ok for p in result.points):
        raise CncError(f"no point could be simulated; the first error:\n{result.points[0].error}")
    if result.failed:
        raise typer.Exit(EXIT_VIOLATIONS)


def _pool_text(workers: int | None, n_points: int) -> str:
    from controller.study.pool import worker_count

    n = worker_count(workers, n_points)
    return "this process" if n == 1 else f"a local pool of {n} workers"


def _run_with_progress(sweep, out: Path, workers: int | None, scheduler: str | None, fresh: bool, console):
    """run_sweep under a rich progress bar (count, elapsed, ETA; cached points count at once)."""
    from rich.progress import (
        BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn,
    )

    from controller.study.sweep_run import run_sweep

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("elapsed"),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    # no refresh thread with the local pool: its workers are forked from a single-threaded
    # process (fast and safe); the pool loop redraws the bar instead (tick)
    threaded = scheduler is not None or workers == 1
    with Progress(*columns, console=console, auto_refresh=threaded) as bar:
        task = bar.add_task("sweeping", total=len(sweep.points))
        failed = 0

        def advance(point) -> None:
            nonlocal failed
            failed += not point.ok
            bar.update(task, advance=1, description=f"sweeping ({failed} failed)" if failed else "sweeping")
            bar.refresh()

        try:
            return run_sweep(sweep, out, workers=workers, scheduler=scheduler, fresh=fresh, progress=advance,
                             tick=bar.refresh)
        except OSError as exc:  # the cache could not be written
            raise OutputError(f"{out}/cache: cannot write a result ({exc.strerror or exc})") from None
        except KeyboardInterrupt:
            bar.stop()
            console.print(f"interrupted: finished points are kept in {out}/cache; rerun the same command to resume",
                          markup=False)
            raise


def _print_summary(con, result, written, out: Path) -> None:
    from controller.study.sweep_report import TIME_KEY, commands
    from controller.study.sweep_spec import format_value, short_names

    key = written.error_metric
    con.print(f"{len(result.points)} points: {result.computed} computed, {result.reused} from the cache, "
              f"{len(result.failed)} failed", markup=False)
    for p in result.failed[:SHOWN_FAILURES]:
        con.print(f"  point {p.index} ({p.status}, {p.label()}): {p.error.splitlines()[0] if p.error else ''}",
                  markup=False)
    warned = [p for p in result.points if p.warning_count]
    if warned:
        con.print(f"{len(warned)} point(s) raised Python warnings (kept in sweep.json), e.g. {warned[0].warnings[0]}",
                  markup=False)
    by_index = {p.index: p for p in result.points}
    table = Table(title="Pareto front", caption=f"error = {key}", header_style="bold")
    names = short_names([s.name for s in result.sweep.params])
    for name in names + ["cycle time (s)", "error (µm)", "violations"]:
        table.add_column(name, justify="right", overflow="fold")
    for i in written.front:
        p = by_index[i]
        table.add_row(*(format_value(v) for _, v in p.values), f"{p.metrics[TIME_KEY]:.3f}",
                      f"{p.metrics[key] * 1000:.2f}", str(p.metrics.get("limit_violations", "")))
    con.print(table)
    rec = written.recommendation
    if rec is not None:
        if rec.point is None:
            best = rec.closest
            text = (f"; the most accurate point reaches {best.metrics[key] * 1000:.2f} µm ({best.label()})"
                    if best is not None else "")
            con.print(f"no point reaches {key} ≤ {rec.target_error_mm * 1000:g} µm{text}", markup=False)
        else:
            p = rec.point
            con.print(f"recommended for {key} ≤ {rec.target_error_mm * 1000:g} µm: {p.label()}  "
                      f"(cycle time {p.metrics[TIME_KEY]:.3f} s, {key} {p.metrics[key] * 1000:.2f} µm)",
                      markup=False)
            for line in commands(result.sweep, p):
                con.print(f"  {line}", markup=False)
    con.print(f"wrote {', '.join(f.name for f in written.files)} in {out}/", markup=False)
