"""``vcnc simulate PROGRAM -m kx10``: run a program through the virtual controller."""

from __future__ import annotations

import json
from functools import partial
from pathlib import Path
from typing import Annotated, Optional

import numpy as np
import typer

from controller.cli.console import (
    EXIT_VIOLATIONS, FoldTable, OutputError, err_console, hms, out_console, plain, writable_file, writable_folder,
)
from controller.cli.options import (
    DEFAULT_MACHINE, DialectOption, LoopLimitOption, MachineOption, OutOption, ProgramArgument,
    SetOption,
)
from controller.errors import CncError, printable
from controller.io import atomic_write, atomic_write_text, write_figure

TRACE_HEADER = "t_s,x_mm,y_mm,z_mm,feed_mm_s,line,x_act_mm,y_act_mm,z_act_mm"
TRACE_FORMAT = ["%.6f", "%.6f", "%.6f", "%.6f", "%.4f", "%d", "%.6f", "%.6f", "%.6f"]


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` command to the main ``vcnc`` app."""
    app.command("simulate")(simulate_command)


def parse_start(text: str | None) -> tuple[float, float, float] | None:
    """``--start x,y,z`` (mm) as a tuple, None when not given (finite numbers within the NC
    value range, :data:`controller.nc.expr.MAX_NUMBER`)."""
    from controller.nc.expr import MAX_NUMBER

    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(abs(v) < MAX_NUMBER for v in values):
        raise CncError(f"--start {text!r}: expected three finite numbers x,y,z in mm (at most {MAX_NUMBER:.0e} "
                       f"in magnitude)")
    return values


def simulate_command(
    program: ProgramArgument,
    machine: MachineOption = DEFAULT_MACHINE,
    set_: SetOption = None,
    out: OutOption = None,
    trace: Annotated[bool, typer.Option("--trace", help="write DIR/trace.csv (one row per IPO cycle)")] = False,
    reference: Annotated[bool, typer.Option("--reference", help="also compute the toppra time-optimal bound")] = False,
    plot: Annotated[bool, typer.Option("--plot", help="write DIR/feed.png and DIR/contour.png")] = False,
    start: Annotated[Optional[str], typer.Option("--start", metavar="X,Y,Z", help="start position x,y,z in mm")]
    = None,
    dialect: DialectOption = None,
    strict: Annotated[bool, typer.Option(
        "--strict", help="exit 1 on any limit violation, or any cycle a machine rule exempts (see --allow)")] = False,
    allow: Annotated[Optional[list[str]], typer.Option(
        "--allow", metavar="RULE", help="with --strict, accept the cycles this rule exempts, e.g. knee_MD32310 "
        "(repeatable)")] = None,
    allow_travel: Annotated[bool, typer.Option(
        "--allow-travel", help="simulate a path outside the software limits (axes.*.min_mm/max_mm) and report it "
                               "as position violations (default: an error naming the NC line)")] = False,
    loop_limit: LoopLimitOption = None,
    optional_stop: Annotated[bool, typer.Option("--optional-stop", help="M1 stops (the machine's optional-stop "
                                                "switch on; same as --set cycle.optional_stop=true)")] = False,
    blocks: Annotated[Optional[Path], typer.Option(
        "--blocks", metavar="FILE", help="write the time per NC line to FILE (CSV: line, start, duration, programmed, "
                                         "mean and lowest feed in mm/min, binding limit)")] = None,
) -> None:
    """Simulate PROGRAM on a machine: cycle time, slowdown and why, following and contour error."""
    # imported when the command runs, not with the app: `vcnc --help` and the light commands
    # start without the simulation stack (scipy, ruckig, ...) and rich's progress bars
    from rich.progress import BarColumn, Progress, SpinnerColumn, TaskProgressColumn, TextColumn, TimeElapsedColumn, \
        TimeRemainingColumn

    from controller.ipo.limits import RULES
    from controller.simulate import simulate

    allowed = check_rules(allow or (), RULES)
    if (trace or plot) and out is None:
        out = Path("vcnc-out")
    start_mm = parse_start(start)
    if out is not None:
        writable_folder(out)
    if blocks is not None:
        writable_file(blocks, "the block table")
    # the stages as a spinner; the cycle loop (countable: the IPO cycles of the set-point stream)
    # with a bar, percent and ETA
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=err_console, transient=True) as bar:
        task = bar.add_task("starting", total=None)

        from controller.cli.blocks import BlockTimes, write_blocks

        times = BlockTimes() if blocks is not None else None

        def run(on_chunk=None):
            if times is not None:
                on_chunk = times if on_chunk is None else _both(on_chunk, times)
            overrides = [*(set_ or ()), *(["cycle.optional_stop=true"] if optional_stop else [])]
            return simulate(program, machine, overrides=overrides, dialect=dialect, start_mm=start_mm,
                            reference=reference, progress=lambda stage: bar.update(task, description=stage),
                            on_chunk=on_chunk, allow_travel=allow_travel, loop_limit=loop_limit,
                            cycle_progress=partial(cycle_bar, bar, []))

        if trace:  # every IPO cycle is written while it is simulated (the run keeps only a decimated copy)
            done = []
            try:
                out.mkdir(parents=True, exist_ok=True)
                atomic_write(out / "trace.csv", lambda f: done.append(run(TraceWriter(f))))
            except OSError as exc:
                raise OutputError(f"{out}: cannot write the results ({exc.strerror or exc})") from None
            result = done[0]
        else:
            result = run()
    print_summary(result, out_console)
    if blocks is not None:
        try:
            write_blocks(blocks, result, times)
        except OSError as exc:
            raise OutputError(f"{blocks}: cannot write the block table ({exc.strerror or exc})") from None
        out_console.print(printable(f"time per NC line written to {blocks}"), markup=False)
    if out is not None:
        try:
            write_outputs(result, out, plot=plot)
        except OSError as exc:
            raise OutputError(f"{out}: cannot write the results ({exc.strerror or exc})") from None
        out_console.print(f"results written to {out}/", markup=False)
    if strict and strict_failures(result.metrics, allowed):
        raise typer.Exit(EXIT_VIOLATIONS)


def cycle_bar(bar, task: list, done: int, total: int) -> None:
    """``cycle_progress`` hook: an "IPO cycles" task of ``bar`` (a rich Progress), made on the
    first call (``task`` holds its id), with the cycles done of the total: percent and ETA."""
    if not task:
        task.append(bar.add_task("  IPO cycles", total=total))
    bar.update(task[0], completed=done, total=total)


def _both(first, second):
    """One ``on_chunk`` hook that calls ``first`` then ``second``."""
    def each(rows, actual_mm) -> None:
        first(rows, actual_mm)
        second(rows, actual_mm)
    return each


def check_rules(names, valid) -> frozenset[str]:
    """The ``--allow`` rule names, each one of ``valid`` (else a usage error, exit 2, listing them)."""
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise typer.BadParameter(f"unknown rule {unknown[0]!r}; the rules are: {', '.join(valid)}",
                                 param_hint="'--allow'")
    return frozenset(names)


def strict_failures(metrics: dict, allowed: frozenset[str] = frozenset()) -> list[str]:
    """What fails ``--strict`` in a run's metrics: the violations, and every rule with exempted
    cycles that is not ``allowed`` (``[]``: the run passes)."""
    out = [f"{metrics['limit_violations']} cycles violate a limit"] if metrics["limit_violations"] else []
    return out + [f"{n} cycles exempted by {rule}" for rule, n in metrics["limit_exemptions"].items()
                  if n and rule not in allowed]


def print_summary(result, console) -> None:
    """The run's numbers, its limit violations, exemptions by rule and limit use, and its slowest
    zones (by time lost against the programmed feed)."""
    m = result.metrics
    t = FoldTable(show_header=False, box=None, pad_edge=False)
    t.add_column(style="bold")
    t.add_column()
    t.add_row("program", plain(f"{result.program.file} ({m['blocks']} blocks, {result.program.dialect.value})"))
    t.add_row("machine", f"{result.machine.name}, IPO cycle {m['ipo_cycle_s'] * 1000:g} ms, {m['profile'].upper()}")
    t.add_row("cycle time", f"{m['cycle_time_s']:.3f} s ({hms(m['cycle_time_s'])})")
    split = {k: v for k, v in m["cycle_time_by_category_s"].items() if v > 0}
    if set(split) - {"feed", "rapid"}:
        t.add_row("  by category", ", ".join(f"{k.replace('_', ' ')} {v:.3f} s" for k, v in split.items()))
    t.add_row("nominal time L/F", f"{m['nominal_time_s']:.3f} s   (path {m['path_length_mm']:.1f} mm)")
    t.add_row("slowdown", f"{m['slowdown']:.3f}   (time below 50 % of F: {m['time_share_below_50pct']:.1%}, "
                          f"below 90 %: {m['time_share_below_90pct']:.1%})")
    if m.get("reference_failure"):
        t.add_row("time-optimal bound", plain(f"none: {m['reference_failure']}"))
    elif "reference_time_s" in m:
        t.add_row("time-optimal bound", f"{m['reference_time_s']:.3f} s (toppra, no jerk limit); "
                                        f"cycle / bound = {m['cycle_time_over_reference']:.3f}")
    t.add_row("following error", f"max {m['max_following_error_mm'] * 1000:.1f} µm")
    t.add_row("contour error", f"max {m['max_contour_error_mm'] * 1000:.1f} µm, "
                               f"RMS {m['rms_contour_error_mm'] * 1000:.1f} µm")
    t.add_row("limit violations", f"{m['limit_violations']} cycles (no machine rule allows them)")
    exempt = m["limit_exemptions"]
    t.add_row("limit exemptions", ", ".join(f"{rule} {n} cycles" for rule, n in exempt.items()) if exempt
              else "none (no machine rule applies)")
    at = m["axis_limit_use_at"]
    for k, q in enumerate(("velocity", "acceleration", "jerk")):  # the largest |value| / axis limit, no rule
        where = f"   (axis {at[q]['axis']}, line {at[q]['line']}, t = {at[q]['t_s']:.3f} s)" if at[q]["axis"] else ""
        t.add_row("axis limit use" if k == 0 else "", f"{q} {m['axis_limit_use'][q]:.1%}{where}")
    console.print(t)
    from controller.ipo.limits import AXIS_LIMIT  # (loaded with the run)

    for v in result.violations:
        rule = "" if v.rule == AXIS_LIMIT else f", allowance of {v.rule}"
        relation = "beyond the software limit" if v.quantity == "position" else ">"
        console.print(f"  line {v.line}: axis {v.axis} {v.quantity} {v.value:.6g} {relation} {v.limit:.6g}{rule} "
                      f"({v.cycles} cycles, worst at t = {v.t_s:.3f} s)", markup=False)
    zones = m.get("slowest_zones", [])
    if zones:
        z = FoldTable(title="slowest zones", header_style="bold")
        for col in ("NC lines", "s (mm)", "time (s)", "lost (s)", "min feed / F", "binding limit"):
            z.add_column(col)
        for zone in zones:
            lines = zone["lines"]
            z.add_row(f"{lines[0]}–{lines[-1]}" if lines else "", f"{zone['s_start_mm']:.1f}–{zone['s_end_mm']:.1f}",
                      f"{zone['duration_s']:.3f}", f"{zone['lost_s']:.3f}", f"{zone['min_feed_ratio']:.2f}",
                      zone["binding_limit"] + (f" ({zone['axis']})" if zone["axis"] else ""))
        console.print(z)


def write_outputs(result, out: Path, plot: bool) -> None:
    """metrics.json (+ figures), each written atomically (the trace is written during the run)."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "metrics.json", json.dumps(result.to_dict(), indent=1) + "\n")
    if plot:
        for kind in ("feed", "contour"):
            write_figure(out / f"{kind}.png", result.plot(kind), dpi=120)


class TraceWriter:
    """``on_chunk`` hook of :func:`controller.simulate.simulate`: one CSV row per IPO cycle,
    commanded and actual positions (µm resolution is kept: 1e-6 mm)."""

    def __init__(self, f) -> None:
        self.f = f
        f.write(TRACE_HEADER + "\n")

    def __call__(self, rows, actual_mm) -> None:
        block = np.column_stack([rows.t_s, rows.pos_mm, rows.feed_mm_s, rows.line, actual_mm])
        np.savetxt(self.f, block, fmt=TRACE_FORMAT, delimiter=",")
