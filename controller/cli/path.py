"""``vcnc path PROGRAM``: the controller's path of a program (thin layer over ``controller.path``).

    vcnc path part.mpf [-m kx10] [--set controller.bspline_knots=uniform]
                       [--step-mm 0.01] [--export path.csv] [--plot path.png] [--error]

Prints a summary (elements by kind, length, corners, stops, bounding box);
``--export`` writes ``s_mm,x_mm,y_mm,z_mm,line`` every ``--step-mm`` (every block
boundary included); ``--plot`` draws the programmed points and the path
coloured by interpolation type (XY and XZ views, equal scaling:
:mod:`controller.analysis.path_figure`); ``--error`` prints the interpolation error Er
against the CAM polyline.  Files are written atomically; a write failure is exit code 3
(see ``controller.cli.app``).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Annotated, Optional

import typer

from controller.cli.console import FoldTable, OutputError, bold, out_console, writable_file
from controller.cli.options import (
    DEFAULT_MACHINE, DialectOption, LoopLimitOption, MachineOption, ProgramArgument, SetOption,
)
from controller.errors import CncError
from controller.io import write_figure
from machine_models import load_machine

# The stages (numpy/scipy path geometry, matplotlib) are imported inside the functions that use
# them, so that `vcnc --help` and the other commands start without them.


def register(app: typer.Typer) -> None:
    """Add the ``path`` command to the main ``vcnc`` app."""
    app.command("path")(path_command)


def path_command(
    program: ProgramArgument,
    machine: MachineOption = DEFAULT_MACHINE,
    set_: SetOption = None,
    dialect: DialectOption = None,
    step_mm: Annotated[float, typer.Option("--step-mm", metavar="MM", min=1e-6,
                                           help="sample step of export and Er, mm")] = 0.01,
    export: Annotated[Optional[Path], typer.Option("--export", metavar="FILE.csv",
                                                   help="write s_mm,x_mm,y_mm,z_mm,line CSV")] = None,
    plot: Annotated[Optional[Path], typer.Option("--plot", metavar="FILE.png",
                                                 help="write a figure (png, pdf, svg)")] = None,
    error: Annotated[bool, typer.Option("--error", help="print the interpolation error Er")] = False,
    loop_limit: LoopLimitOption = None,
) -> None:
    """Build the path the controller makes of PROGRAM: lines, arcs, splines by arc length."""
    from controller.nc import MachineFrame, read_program
    from controller.path import PathSettings, build_path

    if export is not None:
        writable_file(export)
    if plot is not None:
        check_figure_file(plot)
    model = load_machine(machine, set_ or ())
    settings = PathSettings.from_machine(model)
    extra = {} if loop_limit is None else {"loop_limit": loop_limit}
    prog = read_program(program, dialect=dialect, start_mm=tuple(model.start_mm),
                        frame=MachineFrame.from_setup(model.setup), **extra)  # the frame simulate uses
    path = build_path(prog.blocks, settings)
    print_summary(path, prog.file, settings)
    if not path.length_mm > 0 and (export is not None or plot is not None or error):
        raise CncError(f"{prog.file}: the program has no motion: no path to export, plot or measure")
    if export is not None:
        from controller.path.export import write_csv

        s, pos, lines = path.sample(step_mm)
        try:
            write_csv(export, s, pos, lines)
        except OSError as exc:
            raise OutputError(f"cannot write {export}: {exc.strerror or exc}") from exc
        out_console.print(f"wrote {export} ({len(s)} samples every ≤ {step_mm:g} mm)", markup=False)
    if plot is not None:
        from controller.analysis.path_figure import path_figure

        figure = path_figure(path, title=f"{prog.file} ({model.name})")
        try:
            write_figure(plot, figure, dpi=150)
        except OSError as exc:
            raise OutputError(f"cannot write {plot}: {exc.strerror or exc}") from exc
        out_console.print(f"wrote {plot}", markup=False)
    if error:
        print_error(path, step_mm)


def check_figure_file(target: Path) -> Path:
    """``target`` if a figure can be written there in the format of its suffix (checked before
    any work): an unknown suffix is bad input (exit 2), an unwritable place exit 3."""
    from controller.analysis.path_figure import figure_formats

    formats = figure_formats()
    suffix = target.suffix.lstrip(".").lower() or "png"
    if suffix not in formats:
        raise CncError(f"{target}: cannot write a figure as '.{suffix}' (choose one of: {', '.join(sorted(formats))})")
    return writable_file(target, "the figure")


def print_summary(path, name: str, settings) -> None:
    """Elements by kind with their lengths, corners, stops and the bounding box."""
    from controller.path import KIND_NAMES

    con = out_console
    con.print(bold(name), f": {len(path.blocks)} blocks, {len(path.elements)} path elements, "
              f"length {path.length_mm:.4f} mm", sep="", markup=False)
    con.print(f"settings: bspline_knots={settings.bspline_knots}, cspline_window={settings.cspline_window}, "
              f"arc_radius_tolerance_mm={settings.arc_radius_tolerance_mm:g}", markup=False)
    t = path.element_table
    table = FoldTable(title="elements by kind", header_style="bold")
    for col, justify in (("kind", "left"), ("elements", "right"), ("length mm", "right")):
        table.add_column(col, justify=justify)
    counts = Counter(zip(t.kind_code.tolist(), t.rapid.tolist()))
    for (code, rapid), n in sorted(counts.items()):
        sel = (t.kind_code == code) & (t.rapid == rapid)
        label = KIND_NAMES[code] + (" (rapid)" if rapid else "")
        table.add_row(label, str(n), f"{t.length_mm[sel].sum():.4f}")
    con.print(table)
    j = path.joint_table
    con.print(f"joints: {len(j.s_mm)} ({int((~j.tangent_continuous).sum())} corners, "
              f"{int(j.exact_stop.sum())} exact stops, {int(j.motion_change.sum())} rapid/feed changes)",
              markup=False)
    events = Counter(ev.kind for ev in path.events)
    con.print("events: " + (", ".join(f"{k} {n}" for k, n in sorted(events.items())) or "none"), markup=False)
    lo, hi = path.bounding_box()
    con.print("bounding box (mm): " + "  ".join(f"{a} {lo[i]:.4f} .. {hi[i]:.4f}" for i, a in enumerate("XYZ")),
              markup=False)


def print_error(path, step_mm: float) -> None:
    """Er: both directed maxima, RMS and the largest zones with their NC lines."""
    from controller.path.error import interpolation_error

    con = out_console
    er = interpolation_error(path, step_mm=step_mm)
    con.print(f"interpolation error Er (vs the CAM polyline): max {er.max_mm * 1e3:.3f} µm at line "
              f"{er.line_at_max} (s = {er.s_at_max_mm:.4f} mm), RMS {er.rms_mm * 1e3:.3f} µm", markup=False)
    con.print(f"  path -> CAM max {er.path_to_cam_max_mm * 1e3:.3f} µm, CAM -> path max "
              f"{er.cam_to_path_max_mm * 1e3:.3f} µm", markup=False)
    if not er.zones:
        return
    table = FoldTable(title="largest error zones", header_style="bold")
    for col in ("Er µm", "lines", "peak line", "s from mm", "s to mm", "side"):
        table.add_column(col, justify="right")
    for z in er.zones:
        table.add_row(f"{z.value_mm * 1e3:.3f}", f"{z.first_line}-{z.last_line}", str(z.peak_line),
                      f"{z.s_start_mm:.3f}", f"{z.s_end_mm:.3f}", z.direction.replace("_", " "))
    con.print(table)
