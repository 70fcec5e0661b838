"""``vcnc compensate PROGRAM``: node insertion for BSPLINE / CSPLINE programs, Er before and after."""

from __future__ import annotations

import math
import os
import shlex
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.table import Table

from controller import __version__
from controller.cli.console import OutputError, out_console, plain, writable_file
from controller.cli.options import DEFAULT_MACHINE, MachineOption
from controller.errors import CncError, printable
from controller.io import atomic_write_bytes
from machine_models import load_machine

# The compensation (scipy) is imported inside the functions that use it, so that `vcnc --help`
# and the other commands start without it.


def register(app: typer.Typer) -> None:
    """Add the ``compensate`` command to the main ``vcnc`` app."""
    app.command("compensate")(compensate)


def default_output(program: Path) -> Path:
    """``<stem>_comp<ext>`` next to the program."""
    return program.with_name(f"{program.stem}_comp{program.suffix}")


def _same_file(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def compensate(
    program: Annotated[Path, typer.Argument(metavar="PROGRAM", help="NC program with BSPLINE and/or CSPLINE blocks")],
    tolerance: Annotated[float, typer.Option("--tolerance", metavar="MM", help="ε: largest Er wanted, mm")] = 0.025,
    out: Annotated[Optional[Path], typer.Option("-o", "--out", metavar="FILE",
                                                help="output program (default <stem>_comp<ext>)")]
    = None,
    machine: MachineOption = DEFAULT_MACHINE,
) -> None:
    """Insert nodes so that the controller's BSPLINE / CSPLINE path stays within --tolerance of the
    CAM polyline (Msaddek et al. 2018, after Zhao et al. 2013 and Liang et al. 2013).

    Writes the compensated program (same dialect, original lines kept, header comment with this
    command) and prints Er (max, RMS) and block counts before and after.  Never overwrites PROGRAM."""
    from controller.compensation import compensate_program

    if not 0 < tolerance < math.inf:
        raise CncError(f"--tolerance {tolerance:g} mm: must be a positive finite number")
    if not program.is_file():
        raise CncError(f"{program}: no such file")
    target = out if out is not None else default_output(program)
    if _same_file(program, target):
        raise CncError(f"{program}: refusing to overwrite the input program (choose another -o)")
    if target.exists() and target.is_dir():
        raise CncError(f"{target}: is a folder, not an output file")
    writable_file(target, "the compensated program")
    model = load_machine(machine)
    args = ["vcnc", "compensate", str(program), "--tolerance", f"{tolerance:g}", "-o", str(target), "-m", machine]
    header = [f"; compensated by: {shlex.join(args)}  (vcnc {__version__})",
              f"; node insertion after Msaddek et al. 2018 (BSPLINE: Zhao et al. 2013; CSPLINE: Liang et al. "
              f"2013), tolerance {tolerance:g} mm, machine {model.name}"]
    result = compensate_program(program, tolerance, model, header=header)
    try:
        atomic_write_bytes(target, result.output)
    except OSError as exc:
        raise OutputError(f"{target}: cannot write the compensated program ({exc.strerror or exc})") from None
    _print_result(out_console, result, target)


def _print_result(con, r, target: Path) -> None:
    con.print(printable(f"wrote {target}"), markup=False)
    table = Table(title=plain(f"{r.file}: tolerance ε = {r.tolerance_mm * 1000:g} µm"), header_style="bold")
    for name in ("", "before", "after"):
        table.add_column(name, justify="right" if name else "left")
    table.add_row("Er max (µm)", f"{r.er_before.max_mm * 1000:.3f}", f"{r.er_after.max_mm * 1000:.3f}")
    table.add_row("Er RMS (µm)", f"{r.er_before.rms_mm * 1000:.3f}", f"{r.er_after.rms_mm * 1000:.3f}")
    table.add_row("line of max Er", str(r.er_before.line_at_max), str(r.er_after.line_at_max))
    table.add_row("blocks", str(r.blocks_before), str(r.blocks_after))
    for kind in sorted(set(r.spline_blocks_before) | set(r.spline_blocks_after)):
        table.add_row(f"{kind} blocks", str(r.spline_blocks_before.get(kind, 0)),
                      str(r.spline_blocks_after.get(kind, 0)))
    con.print(table)
    for c in r.curves:
        con.print(f"  {c.kind} lines {c.first_line}-{c.last_line}: {c.points_before} -> {c.points_after} points"
                  + _plan_note(c.plan), markup=False)
    if r.untouched_kinds:
        con.print(f"not compensated (unsupported): {', '.join(r.untouched_kinds)}", markup=False)
    verdict = "within" if r.within_tolerance else "NOT within"
    con.print(f"after: max Er {verdict} ε + {r.margin_mm * 1000:g} µm (numerical margin); "
              f"{len(r.unresolved)} place(s) the method cannot reach; {r.runtime_s:.2f} s", markup=False)
    for u in r.unresolved[:20]:
        con.print(f"  {r.file}: line {u.line}: {u.kind}: {u.reason} (Er {u.error_mm * 1000:.3f} µm)", markup=False)


def _plan_note(plan) -> str:
    from controller.compensation import bspline as bs
    from controller.compensation import cspline as cs

    if isinstance(plan, bs.BsplinePlan):
        n = {k: len(plan.points(k)) for k in (bs.INSERTED, bs.LEG_LIMITED, bs.COLLINEAR, bs.TOO_SHORT)}
        return (f" ({n[bs.INSERTED] + n[bs.LEG_LIMITED]} CAM points with 2 control points inserted, "
                f"{n[bs.LEG_LIMITED]} of them at the leg-length limit (Er below ε there), "
                f"{n[bs.COLLINEAR]} nearly straight without insertion, {n[bs.TOO_SHORT]} with legs too short)")
    if isinstance(plan, cs.CsplinePlan):
        refined = plan.sub_chords > 1
        return (f" ({int(refined.sum())} of {len(refined)} blocks got nodes, at most "
                f"{int(plan.sub_chords.max()) - 1} per block; {plan.iterations} verification rounds)")
    return " (not compensated)"
