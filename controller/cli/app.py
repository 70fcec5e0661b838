"""The ``vcnc`` application: the command list, and the one place where errors become exit codes.

Exit codes (every command)
--------------------------
0    success
1    the run finished but found limit violations (``simulate --strict``); ``sweep``: some
     points failed (each is in sweep.csv with its error; the others are written)
2    bad input: NC program, machine model file, ``--set`` override, reference file or a
     command-line option (message ``file:line:col: error: ...`` or the usage error, no
     traceback); ``sweep``: no point could be simulated
3    an output file or folder could not be written (checked before any work where possible)
4    internal error: a bug in vcnc; the traceback is printed, with a request to report it
130  interrupted (Ctrl-C)

Nothing else: ``vcnc --version`` prints the version and exits 0.
"""

from __future__ import annotations

import sys
import traceback
from typing import Annotated

import typer
import typer.core

from controller import __version__
from controller.cli import (
    calibrate, check, compare, compensate, machine, path, simulate, study, sweep, testpiece, validate,
)
from controller.cli.console import (
    EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK, EXIT_OUTPUT, OutputError, err_console,
    out_console,
)
from controller.errors import CncError

def _arguments_by_metavar() -> None:
    """Help shows an argument by its metavar alone (``PROGRAM``), as the options are shown: typer
    0.2x adds the Python type after it (``PROGRAMS <list[Path]>``), which says nothing to a user.
    (Arguments without a metavar keep typer's display; older typers have no such method.)"""
    argument = getattr(typer.core, "TyperArgument", None)
    original = getattr(argument, "display_type_rich", None)
    if original is None or getattr(original, "_vcnc", False):
        return

    def display_type_rich(self, ctx):
        return None if self.metavar else original(self, ctx)

    display_type_rich._vcnc = True
    argument.display_type_rich = display_type_rich


_arguments_by_metavar()

#: Every command module, in the order of ``vcnc --help``; each has ``register(app)``.
COMMANDS = (check, machine, path, simulate, compare, testpiece, compensate, sweep, study, validate, calibrate)

app = typer.Typer(
    name="vcnc",
    help="Virtual CNC controller: what a Sinumerik-840D-like controller does with an NC program.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: option values by their metavar, flags without a type
)


def _print_version(value: bool) -> None:
    if value:
        out_console.print(f"vcnc {__version__}", markup=False)
        raise typer.Exit(EXIT_OK)


@app.callback()
def _options(
    version: Annotated[bool, typer.Option("--version", help="print the version of vcnc and exit", is_eager=True,
                                          callback=_print_version)] = False,
) -> None:
    """Virtual CNC controller: what a Sinumerik-840D-like controller does with an NC program."""


for _command in COMMANDS:
    _command.register(app)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``vcnc`` console script: run the command in ``argv`` (default
    ``sys.argv[1:]``) and return its exit code (see the module docstring)."""
    try:
        # with standalone_mode=False click returns a command's exit code instead of exiting
        code = app(args=argv, standalone_mode=False)
    except CncError as exc:
        err_console.print(exc.render(), markup=False)
        return EXIT_BAD_INPUT
    except typer.Exit as exc:
        return exc.exit_code
    except OutputError as exc:
        err_console.print(f"error: {exc}", markup=False)
        return EXIT_OUTPUT
    except (typer.Abort, KeyboardInterrupt):
        err_console.print("aborted", markup=False)
        return EXIT_INTERRUPTED
    except typer.TyperException as exc:
        # click's usage errors (typer bundles its own click): they know how to show themselves
        if hasattr(exc, "show"):
            exc.show()
            return EXIT_BAD_INPUT
        return _internal_error()
    except Exception:
        return _internal_error()
    return code if isinstance(code, int) else EXIT_OK


def _internal_error() -> int:
    """Print the traceback of the exception being handled and ask for a bug report."""
    err_console.print(traceback.format_exc(), markup=False, end="")
    err_console.print(f"internal error: this is a bug in vcnc {__version__}; please report it with the command line",
                      markup=False)
    return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
