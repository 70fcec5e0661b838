"""Options that several ``vcnc`` commands take, defined once: the machine, ``--set``, the dialect.

Each is a ``typing.Annotated`` type for a command's parameter, e.g.
``machine: MachineOption = DEFAULT_MACHINE``.  ``--set`` values are handed to
:func:`machine_models.load_machine` as given; the loader checks them like the file and names
the machine file in its message.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Optional

import typer

DEFAULT_MACHINE = "kx10"
MACHINE_HELP = "machine model name or TOML file"
SET_HELP = ("override a machine model value, validated like the file, e.g. controller.lookahead_blocks=10 "
            "(repeatable)")
DIALECT_HELP = "NC dialect: sinumerik, fanuc (ISO) or linuxcnc (default: detected from the file)"


def set_option(help_text: str = SET_HELP) -> Any:
    """The ``--set KEY=VALUE`` option (repeatable; ``None`` when absent) with its help text."""
    return Annotated[Optional[list[str]], typer.Option("--set", "-s", metavar="KEY=VALUE", help=help_text)]


MachineOption = Annotated[str, typer.Option("--machine", "-m", metavar="NAME|FILE", help=MACHINE_HELP)]
SetOption = set_option()
DialectOption = Annotated[Optional[str], typer.Option("--dialect", "-d", metavar="DIALECT", help=DIALECT_HELP)]
ProgramArgument = Annotated[Path, typer.Argument(metavar="PROGRAM", help="NC program file")]
OutOption = Annotated[Optional[Path], typer.Option("--out", "-o", metavar="DIR",
                                                   help="folder for metrics.json, trace.csv and the figures")]
#: ``--loop-limit``: None is the reader's default (controller.nc.interpreter.LOOP_LIMIT, which
#: the help text names; the reader is not imported with the app, see controller.cli.app).
LoopLimitOption = Annotated[Optional[int], typer.Option(
    "--loop-limit", metavar="LINES", min=0,
    help="lines a program may execute again in loops before it counts as an endless loop (default 50000)")]
