"""``vcnc machine ...``: show and check machine model files (thin layer over ``machine_models``).

- ``vcnc machine show NAME_OR_PATH [--set KEY=VALUE ...] [--toml]`` prints the model,
  one table per section, with units.
- ``vcnc machine check FILE [--set KEY=VALUE ...]`` validates a file and prints
  ``FILE: ok (name)``; a bad file raises :class:`~controller.errors.MachineConfigError`,
  which ``controller.cli.app.main`` prints and turns into exit code 2.
"""

from __future__ import annotations

from typing import Annotated, Any

import typer
from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

from controller.cli.options import SetOption
from controller.units import per_s_to_per_min
from machine_models import AXIS_NAMES, MachineModel, load_machine
from machine_models.model import (
    MM_PER_M,
    AxisLimits,
    ControllerParams,
    DriveParams,
    field_info,
    kv_to_m_min_per_mm,
)

machine_app = typer.Typer(
    name="machine",
    help="Machine models: show or check a machine file (TOML, internal units mm and s).",
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,
)


def register(app: typer.Typer) -> None:
    """Add the ``machine`` command group to the main ``vcnc`` app."""
    app.add_typer(machine_app, name="machine")


@machine_app.command("show")
def show(
    name_or_path: Annotated[
        str, typer.Argument(metavar="NAME|FILE", help="Shipped machine name (e.g. kx10) or path of a .toml file.")
    ],
    set_: SetOption = None,
    toml: Annotated[
        bool, typer.Option("--toml", help="Print the effective model as TOML instead.")
    ] = False,
) -> None:
    """Print a machine model, one table per section, with units."""
    model = load_machine(name_or_path, set_ or ())
    if toml:
        typer.echo(model.to_toml(), nl=False)
        return
    console = Console(highlight=False)
    console.print(Text.assemble((model.name, "bold"), f": {model.description}"))
    console.print(f"source: {model.source}", markup=False)
    console.print(f"start_mm: {', '.join(_fmt(v) for v in model.start_mm)} mm", markup=False)
    console.print(_controller_table(model))
    console.print(_per_axis_table("Axes", model.axes, AxisLimits))
    console.print(_per_axis_table("Drives", model.drives, DriveParams))


@machine_app.command("check")
def check(
    file: Annotated[str, typer.Argument(metavar="FILE", help="Machine file (.toml) or shipped machine name.")],
    set_: SetOption = None,
) -> None:
    """Validate a machine file: prints ``FILE: ok (name)`` or the first error (exit code 2)."""
    model = load_machine(file, set_ or ())
    typer.echo(f"{file}: ok ({model.name})")


# ---------------------------------------------------------------------------------------


def _new_table(title: str) -> Table:
    table = Table(
        title=Text(title, style="bold"), title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False
    )
    table.add_column("key", no_wrap=True)
    return table


def _controller_table(model: MachineModel) -> Table:
    table = _new_table("[controller]")
    table.add_column("value", justify="right", no_wrap=True)
    table.add_column("unit", no_wrap=True)
    table.add_column("meaning", ratio=1)
    for key, (unit, doc) in field_info(ControllerParams).items():
        value = getattr(model.controller, key)
        shop = _shop_units(key, value)
        table.add_row(key, _fmt(value), unit, f"{shop}; {doc}" if shop else doc)
    return table


def _per_axis_table(title: str, group: Any, cls: type) -> Table:
    table = _new_table(f"[{title.lower()}.x], [{title.lower()}.y], [{title.lower()}.z]")
    for axis in AXIS_NAMES:
        table.add_column(axis.upper(), justify="right", no_wrap=True)
    table.add_column("unit", no_wrap=True)
    table.add_column("meaning", ratio=1)
    for key, (unit, doc) in field_info(cls).items():
        values = [getattr(item, key) for item in group]
        shop = sorted({_shop_units(key, v) for v in values} - {""})
        table.add_row(key, *(_fmt(v) for v in values), unit, "; ".join([*shop, doc]))
    return table


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _shop_units(key: str, value: Any) -> str:
    """The value in shop-floor units where that helps (m/min, m/s², (m/min)/mm, ms), else ""."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return ""
    if key.endswith("_mm_s"):
        return f"{per_s_to_per_min(value) / MM_PER_M:.4g} m/min"
    if key.endswith("_mm_s2"):
        return f"{value / MM_PER_M:.4g} m/s²"
    if key.endswith("_mm_s3"):
        return f"{value / MM_PER_M:.4g} m/s³"
    if key == "kv_1_s":
        return f"{kv_to_m_min_per_mm(value):.4g} (m/min)/mm"
    if key.endswith("_s") and value < 1.0:
        return f"{value * 1000.0:.4g} ms"
    return ""
