"""``vcnc study paper``: the paper study (compensation vs cycle time and surface proxies), one command."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Optional

import typer

from controller.cli.console import OutputError, err_console, out_console, writable_folder
from controller.cli.options import DEFAULT_MACHINE, MachineOption
from controller.errors import printable


def register(app: typer.Typer) -> None:
    """Add the ``study`` command group (``vcnc study paper``) to the main ``vcnc`` app."""
    study = typer.Typer(help="Studies that answer a question end to end (tables, figures).", no_args_is_help=True,
                        rich_markup_mode=None)
    study.command("paper")(paper)
    app.add_typer(study, name="study")


def paper(
    out: Annotated[Path, typer.Option("--out", "-o", metavar="DIR", help="results folder (everything is written "
                                                                          "under it)")] = Path("vcnc-study"),
    figures: Annotated[Optional[Path], typer.Option("--figures", metavar="DIR", help="figures folder (default "
                                                                                       "DIR/figures)")] = None,
    programs: Annotated[Optional[Path], typer.Option(
        "--programs", metavar="DIR", help="folder of testpiece[_paper]_{linear,bspline,cspline}.mpf (default: "
                                          "written into DIR/programs, vcnc testpiece's defaults)")] = None,
    machine: MachineOption = DEFAULT_MACHINE,
    workers: Annotated[Optional[int], typer.Option("--workers", metavar="N",
                                                   help="parallel processes per comparison")] = None,
) -> None:
    """On the standard and the paper test piece: compensate BSPLINE and CSPLINE at 10, 25, 50 µm,
    make the G1 points' G642 and COMPCAD + G642 variants (CTOL = ε), compare all on the machine
    for look-ahead 20 and 100 (CAM reference: the linear program's points; times are motion
    times, the spindle run-up excluded), print the table and write study.csv / study.json / figures.

    Works from any folder and writes only under --out (and --figures if given).  The same as
    ``python -m controller.study.paper``; see programs/README.md, "The study"."""
    # imported when the command runs, not with the app: `vcnc --help` starts without the studies
    from controller.study.paper import FIGURES_DIR, printed, run_study, write_study

    figures = figures if figures is not None else out / FIGURES_DIR
    writable_folder(out)
    writable_folder(figures, "the figures")
    t0 = time.perf_counter()
    try:
        result = run_study(out, source_dir=programs, machine=machine, workers=workers,
                           log=lambda msg: err_console.print(msg, markup=False))
        write_study(result, out, figures)
    except OSError as exc:
        raise OutputError(f"{out}: cannot write the results ({exc.strerror or exc})") from None
    out_console.print(printed(result), markup=False, end="")
    err_console.print(printable(f"study written to {out}/ and {figures}/ in {time.perf_counter() - t0:.1f} s"),
                      markup=False)
