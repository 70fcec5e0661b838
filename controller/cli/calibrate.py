"""``vcnc calibrate PROGRAM LOG [LOG …] [PROGRAM LOG …] -m BASE --fit KEY[,KEY …] -o MODEL.toml``:
fit machine keys to the block times of measured runs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from controller.cli.console import FoldTable, OutputError, err_console, out_console
from controller.cli.options import DEFAULT_MACHINE, DialectOption, MachineOption, SetOption
from controller.errors import CncError


def register(app: typer.Typer) -> None:
    """Add the ``calibrate`` command to the main ``vcnc`` app."""
    app.command("calibrate")(calibrate_command)


def group_inputs(items: list[Path]) -> list[tuple[Path, list[Path]]]:
    """``PROGRAM LOG [LOG …] PROGRAM LOG …`` -> [(program, logs)]: a file whose first line is an SHDR
    observation (``timestamp|…``) is a log of the program before it; anything else starts a program.

    Raises
    ------
    CncError
        A log before any program, a program without logs, or a missing file.
    """
    from controller.validation.shdr import looks_like_shdr

    groups: list[tuple[Path, list[Path]]] = []
    for item in items:
        if not item.is_file():
            raise CncError(f"{item}: no such file")
        if looks_like_shdr(item):
            if not groups:
                raise CncError(f"{item}: a log must follow the NC program it is of (PROGRAM LOG [LOG …] …)")
            groups[-1][1].append(item)
        else:
            groups.append((item, []))
    for program, logs in groups:
        if not logs:
            raise CncError(f"{program}: no log follows this program (PROGRAM LOG [LOG …] …)")
    if not groups:
        raise CncError("give at least one PROGRAM followed by its LOGs")
    return groups


def calibrate_command(
    items: Annotated[list[Path], typer.Argument(metavar="PROGRAM LOG [LOG …] [PROGRAM LOG …]",
                                                help="NC programs, each followed by its MTConnect SHDR logs")],
    fit: Annotated[list[str], typer.Option("--fit", "-f", help="machine keys to fit, KEY or KEY=LO:HI, comma "
                                                               "separated or repeated; axes.*.KEY ties the axes")],
    output: Annotated[Path, typer.Option("--output", "-o", help="the fitted machine model (TOML)")],
    machine: MachineOption = DEFAULT_MACHINE,
    set_: SetOption = None,
    replay: Annotated[bool, typer.Option("--replay/--no-replay",
                                         help="replay the logs' feed/rapid override changes (default)")] = True,
    # 60 = controller.validation.calibrate.MAX_EVALUATIONS (not imported here: it loads scipy)
    max_evaluations: Annotated[int, typer.Option("--max-evaluations", min=1,
                                                 help="least-squares evaluations, besides the Jacobian's")] = 60,
    dialect: DialectOption = None,
) -> None:
    """Fit machine keys (accelerations, jerks, rapid rate, …) to the per-block times of measured runs
    with bounded robust least squares; print each value with its uncertainty and the residual per
    program; write a machine TOML whose fitted values say what they were fitted on."""
    # imported when the command runs: `vcnc --help` starts without the simulation stack
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from controller.io import atomic_write_text
    from controller.validation.calibrate import calibrate, load_case
    from machine_models import load_machine, parse_override

    base = load_machine(machine, set_ or ())
    groups = group_inputs(items)
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=err_console,
                  transient=True) as bar:
        task = bar.add_task("reading the programs and logs", total=None)
        cases = [load_case(p, logs, base, replay=replay, dialect=dialect) for p, logs in groups]
        cal = calibrate(cases, base, fit, max_evaluations=max_evaluations,
                        progress=lambda n, stage: bar.update(task, description=f"evaluation {n}: {stage}"))
    source = Path(base.source)
    base_text = source.read_text(encoding="utf-8") if source.suffix == ".toml" and source.is_file() else None
    also = {}
    for override in set_ or ():
        key, value = parse_override(override)
        also[key] = (value, "--set when calibrated")
    text = cal.toml_text(base_text, also)
    print_calibration(cal, out_console)
    try:
        atomic_write_text(output, text, parents=True)
    except OSError as exc:
        raise OutputError(f"{output}: cannot write the model ({exc.strerror or exc})") from None
    out_console.print(f"fitted model written to {output}", markup=False)


def _g(value: float) -> str:
    return "inf" if value == float("inf") else f"{value:.6g}"


def print_calibration(cal, console) -> None:
    """Fitted keys with their uncertainty and bounds, then each program before and after."""
    t = FoldTable(title=f"fitted on {len(cal.cases)} program(s), {cal.evaluations} evaluations ({cal.status})",
              header_style="bold")
    for col in ("key", "base", "fitted", "± 1σ", "bounds", ""):
        t.add_column(col, justify="left" if col in ("key", "") else "right", no_wrap=col == "key")
    for row in cal.rows():
        t.add_row(row["key"], _g(row["base"]), _g(row["fitted"]), _g(row["sigma"]),
                  f"{_g(row['lower'])}…{_g(row['upper'])}", "at bound" if row["at_bound"] else "")
    console.print(t)
    r = FoldTable(title=f"residual per program, s (robust scale {cal.f_scale_s:.3g} s)", header_style="bold")
    for col in ("program", "runs", "groups", "measured", "before", "after", "error before", "error after",
                "block RMS before", "after"):
        r.add_column(col, justify="left" if col == "program" else "right", no_wrap=col == "program")
    for c in cal.cases:
        r.add_row(c.name, str(c.runs), str(c.groups), f"{c.measured_s:.2f}", f"{c.predicted_before_s:.2f}",
                  f"{c.predicted_after_s:.2f}", f"{c.error_before_pct:+.2f}%", f"{c.error_after_pct:+.2f}%",
                  f"{c.block_rms_before_s:.3f}", f"{c.block_rms_after_s:.3f}")
    console.print(r)
