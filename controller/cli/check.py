"""``vcnc check PROGRAM``: read a program, build its path and summarise it (or list its errors).

The path is built with the machine's path settings, so ``check`` refuses what ``simulate``
refuses before planning (an arc whose radius cannot reach its end point, a spline the
machine's settings cannot make), and its bounding box is the exact one of the path (arcs and
splines that bulge out between the programmed points included).  A path outside the machine's
software limits is reported (``simulate`` refuses it unless ``--allow-travel``).
"""

from __future__ import annotations

from typing import Annotated

import typer

from controller.cli.console import FoldTable, bold, err_console, out_console, plain
from controller.cli.options import (
    DEFAULT_MACHINE, DialectOption, LoopLimitOption, MachineOption, ProgramArgument, SetOption,
)
from controller.errors import printable
from controller.units import S_PER_MIN


def register(app: typer.Typer) -> None:
    """Add the ``check`` command to the main ``vcnc`` app."""
    app.command("check")(check)


def check(
    program: ProgramArgument,
    dialect: DialectOption = None,
    machine: MachineOption = DEFAULT_MACHINE,
    set_: SetOption = None,
    all_warnings: Annotated[bool, typer.Option("--all-warnings", help="list every warning line")] = False,
    loop_limit: LoopLimitOption = None,
) -> None:
    """Read PROGRAM and print what the controller would see: blocks by motion type, dialect,
    units, feed range, path length and exact bounding box, software limits and warnings (or
    the errors)."""
    # the stages are imported when the command runs, not with the app: `vcnc --help` starts without
    # them; the path stage (scipy) only once the program is read, so a bad program fails fast
    from controller.nc import read_program
    from machine_models import load_machine

    model = load_machine(machine, set_ or ())
    prog = _read_with_progress(read_program, program, dialect, loop_limit, model)
    from controller.path import PathSettings, build_path
    from controller.path.travel import travel_excesses

    path = build_path(prog.blocks, PathSettings.from_machine(model))
    summary = prog.summary()
    con = out_console
    con.print(bold(prog.file), f": {len(prog.blocks)} blocks from {prog.lines_read} lines read", sep="", markup=False)
    con.print(f"dialect: {prog.dialect.value} ({prog.dialect_reason})", markup=False)
    con.print(f"units as programmed: {', '.join(sorted(summary.units)) or '-'} (blocks are in mm)", markup=False)
    table = FoldTable(title="blocks by motion", show_header=True, header_style="bold")
    table.add_column("motion")
    table.add_column("blocks", justify="right")
    for name, count in sorted(summary.blocks_by_motion.items(), key=lambda kv: -kv[1]):
        table.add_row(plain(name), str(count))
    con.print(table)
    if summary.feed_min_mm_s is not None:
        con.print(f"feed: {summary.feed_min_mm_s * S_PER_MIN:.6g} .. {summary.feed_max_mm_s * S_PER_MIN:.6g} mm/min",
                  markup=False)
    if path.length_mm > 0:
        lo, hi = path.bounding_box()
        con.print(f"path: {path.length_mm:.4f} mm; bounding box of the path (mm): "
                  + "  ".join(f"{axis} {lo[i]:.4f} .. {hi[i]:.4f}" for i, axis in enumerate("XYZ")), markup=False)
        excesses = travel_excesses(path, [(a.min_mm, a.max_mm) for a in model.axes])
        if excesses:
            con.print(f"software limits of {model.name}: the path leaves the travel (simulate refuses it unless "
                      "--allow-travel):", markup=False)
            for ex in excesses:
                con.print(printable(f"  {prog.file}: line {ex.loc.line}: {ex.describe()}"), markup=False)
        else:
            con.print(f"software limits of {model.name}: the path stays within the travel", markup=False)
    else:
        con.print("path: no motion", markup=False)
    print_warnings(prog, all_warnings)


def _read_with_progress(read_program, program, dialect, loop_limit, model):
    """read_program under a progress bar (percent of the file, lines executed) on long programs, in
    the machine's frame (its start position and work offsets, as simulate reads it)."""
    from controller.nc import MachineFrame

    from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("reading"), BarColumn(), TaskProgressColumn(), TextColumn("{task.fields[lines]} lines"),
                  TimeElapsedColumn(), console=err_console, transient=True) as bar:
        task = bar.add_task("reading", total=None, lines=0)

        def progress(lines: int, done: int, total: int) -> None:
            bar.update(task, completed=done, total=max(total, 1), lines=lines)

        extra = {} if loop_limit is None else {"loop_limit": loop_limit}
        return read_program(program, dialect=dialect, progress=progress, start_mm=tuple(model.start_mm),
                            frame=MachineFrame.from_setup(model.setup), **extra)


def print_warnings(prog, all_warnings: bool = False) -> None:
    """Warnings grouped by message, with their line numbers (first 5 each unless ``all_warnings``)."""
    if not prog.warnings:
        out_console.print("warnings: none")
        return
    groups: dict[str, list[int]] = {}
    for w in prog.warnings:
        groups.setdefault(w.message, []).append(w.loc.line)
    total = sum(prog.warning_counts.values())
    out_console.print(f"warnings: {total} ({len(groups)} kinds)", markup=False)
    for message, lines in groups.items():
        count = prog.warning_counts.get(message)
        shown = lines if all_warnings else lines[:5]
        more = "" if len(shown) == len(lines) else ", ..."
        suffix = f" ({count} times)" if count and count > 1 else ""
        out_console.print(printable(f"  {prog.file}: line {', '.join(map(str, shown))}{more}: {message}{suffix}"),
                          markup=False)
