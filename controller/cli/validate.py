"""``vcnc validate PROGRAM LOG [LOG …] -m MODEL``: vcnc's prediction against measured runs of a real machine."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from controller import __version__
from controller.cli.console import FoldTable, OutputError, err_console, out_console
from controller.cli.options import DEFAULT_MACHINE, DialectOption, MachineOption, SetOption
from controller.io import write_figure

#: Resolution of the validation figures, dots per inch.
FIGURE_DPI = 110
#: Line groups shown in the terminal (the largest differences first); all are in validation.json.
TERMINAL_BLOCKS = 12


def register(app: typer.Typer) -> None:
    """Add the ``validate`` command to the main ``vcnc`` app."""
    app.command("validate")(validate_command)


def validate_command(
    program: Annotated[Path, typer.Argument(help="NC program the logs are of")],
    logs: Annotated[list[Path], typer.Argument(help="MTConnect SHDR logs of runs of the program")],
    machine: MachineOption = DEFAULT_MACHINE,
    set_: SetOption = None,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="directory for validation.json and the "
                                                                     "figures")] = None,
    report: Annotated[bool, typer.Option("--report", help="also write DIR/report.html (self-contained)")] = False,
    replay: Annotated[bool, typer.Option("--replay/--no-replay",
                                         help="replay the logs' feed/rapid override changes (default)")] = True,
    dialect: DialectOption = None,
) -> None:
    """Compare vcnc with measured runs: total cycle time (median of the runs), time per category
    (tool change, spindle, rapid, feed, dwell, other) and per block (the lines the log shows)."""
    # imported when the command runs: `vcnc --help` starts without the simulation stack
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from controller.validation.compare import validate

    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=err_console,
                  transient=True) as bar:
        task = bar.add_task("reading the logs", total=None)
        v = validate(program, logs, machine, overrides=set_ or (), replay=replay, dialect=dialect,
                     progress=lambda stage: bar.update(task, description=stage))
    print_validation(v, out_console)
    for w in v.warnings:
        err_console.print(f"warning: {w}", markup=False)
    if out is None and report:
        out = Path("vcnc-validate")
    if out is None:
        return
    try:
        written = write_outputs(v, out, report)
    except OSError as exc:
        raise OutputError(f"{out}: cannot write the results ({exc.strerror or exc})") from None
    out_console.print(f"results written to {out}/ ({', '.join(p.name for p in written)})", markup=False)


def _f(value, fmt: str = ".2f") -> str:
    if value is None or value != value:
        return "–"
    return format(value, fmt)


def print_validation(v, console) -> None:
    """Summary, runs, categories and the line groups with the largest differences."""
    d = v.to_dict()
    t = FoldTable(show_header=False, box=None, pad_edge=False)
    t.add_column(style="bold")
    t.add_column()
    t.add_row("program", v.program)
    t.add_row("machine", v.machine.name)
    t.add_row("runs", f"{len(v.compared)} complete of {len(v.runs)}; overrides "
                      f"{'replayed' if v.replay else 'not replayed (--no-replay)'}")
    t.add_row("measured", f"{d['measured_cycle_time_s']:.2f} s (median)")
    t.add_row("predicted", f"{d['predicted_cycle_time_s']:.2f} s")
    t.add_row("error", f"{d['cycle_time_error_pct']:+.2f} %")
    t.add_row("blocks within 10 %", f"{d['share_within_10pct']:.1%} of the measured time "
                                    f"({d['block_groups']} line groups)")
    console.print(t)
    runs = FoldTable(title="runs (s)", header_style="bold")
    for col in ("log#run", "measured", "predicted", "error %", "feed override", "used"):
        runs.add_column(col, justify="left" if col == "log#run" else "right")
    for r in d["runs"]:
        ovr = f"{r['feed_override_start_pct']:g} %" + (f", {r['feed_override_changes']} changes"
                                                      if r["feed_override_changes"] else "")
        runs.add_row(f"{Path(r['log']).name}#{r['run']}", _f(r["measured_cycle_time_s"]),
                     _f(r["predicted_cycle_time_s"]), _f(r["error_pct"], "+.2f"), ovr,
                     "yes" if r["used"] else f"no: {r['end_reason']}")
    console.print(runs)
    cats = FoldTable(title="time by category (s, median of the runs)", header_style="bold")
    model = all("model_s" in row for row in d["by_category"].values())
    for col in ("category", "measured", "predicted", "difference") + (("model's own split",) if model else ()):
        cats.add_column(col, justify="left" if col == "category" else "right")
    for name, row in d["by_category"].items():
        diff = row["predicted_s"] - row["measured_s"]
        cells = [name, _f(row["measured_s"]), _f(row["predicted_s"]), _f(diff, "+.2f")]
        if model:
            cells.append(_f(row["model_s"]))
        cats.add_row(*cells)
    console.print(cats)
    blocks = sorted(d["blocks"], key=lambda b: -abs(b["predicted_s"] - b["measured_s"]))[:TERMINAL_BLOCKS]
    bt = FoldTable(title=f"largest differences of {len(d['blocks'])} line groups (all in validation.json)",
               header_style="bold")
    for col in ("lines", "category", "measured (s)", "predicted (s)", "error (%)"):
        bt.add_column(col, justify="left" if col in ("lines", "category") else "right")
    for b in blocks:
        lines = str(b["line"]) if b["line"] == b["last_line"] else f"{b['line']}–{b['last_line']}"
        bt.add_row(lines, b["category"], _f(b["measured_s"]), _f(b["predicted_s"]), _f(b["error_pct"], "+.1f"))
    console.print(bt)


def write_outputs(v, out: Path, report: bool) -> list[Path]:
    """validation.json, the two figures and (``report``) report.html, each written atomically."""
    from controller.analysis.html_report import write_report
    from controller.analysis.tables import write_json
    from controller.validation.figures import figures

    out.mkdir(parents=True, exist_ok=True)
    d = v.to_dict()
    written = [write_json(out / "validation.json", d)]
    figs = figures(v)
    for name, fig in figs.items():
        written.append(write_figure(out / f"{name}.png", fig, dpi=FIGURE_DPI, metadata={"Software": None}))
    if report:
        summary = [{"key": k, "value": d[k]} for k in ("measured_cycle_time_s", "predicted_cycle_time_s",
                                                      "cycle_time_error_pct", "share_within_10pct", "runs_used",
                                                      "override_replay")]
        cats = [{"category": k, **row} for k, row in d["by_category"].items()]
        runs = [{k: r[k] for k in ("log", "run", "start_utc", "measured_cycle_time_s", "predicted_cycle_time_s",
                                   "error_pct", "feed_override_changes", "replayed", "used", "end_reason")}
                for r in d["runs"]]
        written.append(write_report(
            out / "report.html", f"vcnc validation: {Path(v.program).name} on {v.machine.name}",
            tables={"summary": summary, "by category (s)": cats, "runs": runs, "line groups": d["blocks"]},
            figures={"cumulative time along the program": figs["cumulative_time"],
                     "feed over time": figs["feed_time"]},
            machine_dict=v.machine.to_dict(),
            command_line="vcnc " + " ".join(shlex.quote(a) for a in sys.argv[1:]), version=__version__,
            notes="Measured: ACTIVE → PROGRAM_COMPLETED of each complete run, time per line from the log's "
                  "Block_Number changes; predicted: vcnc's simulation of each run (overrides replayed: "
                  f"{'yes' if v.replay else 'no'}). Warnings: {'; '.join(v.warnings) or 'none'}."))
    return written
