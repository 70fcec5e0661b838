"""``vcnc compare A B [C ...] -m kx10``: programs side by side (table, CSV/JSON, figures, report)."""

from __future__ import annotations

import re
import shlex
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from controller import __version__
from controller.cli.console import FoldTable, OutputError, err_console, out_console, plain, writable_folder
from controller.cli.options import DEFAULT_MACHINE, MachineOption, SetOption
from controller.errors import printable
from controller.io import write_figure
from machine_models import load_machine

#: Resolution of the comparison figures, dots per inch.
FIGURE_DPI = 110


def register(app: typer.Typer) -> None:
    """Add the ``compare`` command to the main ``vcnc`` app."""
    app.command("compare")(compare_command)


def compare_command(
    programs: Annotated[list[Path], typer.Argument(metavar="PROGRAMS", help="NC programs; the first is the baseline")],
    machine: MachineOption = DEFAULT_MACHINE,
    set_: SetOption = None,
    reference: Annotated[Optional[Path], typer.Option(
        "--reference", metavar="FILE",
        help="CAM reference: NC program (its points) or CSV x_mm,y_mm,z_mm; default: the first "
                            "program's points")] = None,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", metavar="DIR", help="output folder")] = None,
    report: Annotated[bool, typer.Option("--report", help="write DIR/report.html (self-contained)")] = False,
    workers: Annotated[Optional[int], typer.Option("--workers", metavar="N",
                                                   help="parallel processes (default: cores)")] = None,
) -> None:
    """Run every program on the same machine and compare cycle time, slowdown, Er, E, contour and
    total errors and the surface proxies (one column per program)."""
    # imported when the command runs, not with the app: `vcnc --help` and the light commands
    # start without the simulation stack, matplotlib and rich's progress bars
    from rich.progress import BarColumn, Progress, SpinnerColumn, TaskProgressColumn, TextColumn, TimeElapsedColumn, \
        TimeRemainingColumn

    from controller.analysis.html_report import write_report
    from controller.analysis.tables import write_csv, write_json
    from controller.study.comparison import compare
    from controller.study.comparison_figures import figures

    if out is None and report:
        out = Path("vcnc-compare")
    if out is not None:
        writable_folder(out)
    # countable work: the programs (percent and ETA as each run finishes)
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=err_console, transient=True) as bar:
        task = bar.add_task(f"simulating {len(programs)} programs", total=len(programs))
        cmp = compare([str(p) for p in programs], machine, overrides=set_ or (), reference=reference,
                      workers=workers, progress=lambda done, total: bar.update(task, completed=done, total=total))
    table, legend = terminal_table(cmp, machine)
    out_console.print(table)
    for line in legend:
        out_console.print(printable(line), markup=False)
    if out is None:
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "comparison.json", cmp.metrics())
        write_csv(out / "comparison.csv", cmp.rows)
        figs = figures(cmp)
        for name, fig in zip(figure_file_names(figs), figs.values()):
            write_figure(out / name, fig, dpi=FIGURE_DPI)
        if report:
            mach = load_machine(machine, set_ or ())
            write_report(out / "report.html", f"vcnc comparison: {', '.join(cmp.names)}",
                         tables={"comparison": cmp.rows}, figures=figs, machine_dict=mach.to_dict(),
                         command_line="vcnc " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
                         version=__version__, notes=f"CAM reference: {cmp.reference}. E is measured against "
                                                    f"the first program's controller path.")
    except OSError as exc:
        raise OutputError(f"{out}: cannot write the results ({exc.strerror or exc})") from None
    out_console.print(f"results written to {out}/", markup=False)


def _fmt(value, unit: str = "") -> str:
    from controller.analysis.tables import format_value  # the one rule of every table (0 within rounding)

    return format_value(value, unit)


def figure_file_names(figs: dict) -> list[str]:
    """A file name ``<key>.png`` per figure, with anything but letters, digits, ``-``, ``_`` and
    ``.`` of the key (a program's path: ``feed_a/sample.mpf``) as ``_``, made distinct."""
    names: list[str] = []
    for key in figs:
        stem = re.sub(r"[^A-Za-z0-9._-]", "_", str(key)).strip(".") or "figure"
        name, k = f"{stem}.png", 1
        while name in names:
            k += 1
            name = f"{stem}_{k}.png"
        names.append(name)
    return names


def terminal_table(cmp, machine: str, width: int | None = None) -> tuple[FoldTable, list[str]]:
    """Metric rows, one column per program, and the legend of the column headers.

    The headers are the programs' file stems where that keeps them distinct, else their paths.
    When the table would be wider than ``width`` (default: the terminal's), the headers become
    ``#1``, ``#2``, … and the legend (printed below the table, never cut) names each program in
    full; metric names that still do not fit wrap (:class:`~controller.cli.console.FoldTable`).
    """
    names = [Path(n).stem for n in cmp.names]
    if len(set(names)) != len(names):
        names = list(cmp.names)
    cells = [[_fmt(row.get(n), row.get("unit", "")) for n in cmp.names] for row in cmp.rows]
    metric_w = max([len("metric")] + [len(str(row.get("metric", ""))) for row in cmp.rows])
    unit_w = max([len("unit")] + [len(str(row.get("unit", ""))) for row in cmp.rows])
    value_w = [max([0] + [len(c[k]) for c in cells]) for k in range(len(names))]
    wide = metric_w + unit_w + sum(max(len(n), w) for n, w in zip(names, value_w)) + 3 * (len(names) + 2) + 1
    legend: list[str] = []
    if wide > (width or out_console.width):
        legend = [f"#{k + 1} = {name}" for k, name in enumerate(cmp.names)]
        names = [f"#{k + 1}" for k in range(len(names))]
    t = FoldTable(title=plain(f"comparison on {machine} (CAM reference: {cmp.reference})"), header_style="bold")
    t.add_column("metric")
    t.add_column("unit")
    for name in names:
        t.add_column(plain(name), justify="right", no_wrap=True)
    for row, values in zip(cmp.rows, cells):
        t.add_row(plain(row.get("metric", "")), plain(row.get("unit", "")), *(plain(v) for v in values))
    return t, legend
