"""What every ``vcnc`` command shares: the two consoles, the exit codes, the output checks.

The consoles print user text (file names, NC lines, option values) as typed: rich's emoji codes
are off (``:b:`` stays ``:b:``), and text that goes through rich's markup (tables, titles) is
passed through :func:`plain` first, so ``[bold]`` in a file name is printed, not interpreted.
Tables are :class:`FoldTable`: on a narrow terminal (80 columns) a cell wraps onto more lines
instead of being cut with "…", so a name is always shown whole.
"""

from __future__ import annotations

import os
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from controller.io import check_writable_folder

#: Exit codes of every command (the list is in ``controller.cli.app``).
EXIT_OK = 0
EXIT_VIOLATIONS = 1
EXIT_BAD_INPUT = 2
EXIT_OUTPUT = 3
EXIT_INTERNAL = 4
EXIT_INTERRUPTED = 130

err_console = Console(stderr=True, highlight=False, soft_wrap=True, emoji=False)
out_console = Console(highlight=False, soft_wrap=True, emoji=False)


class FoldTable(Table):
    """A ``rich.table.Table`` whose columns fold text that does not fit (``overflow="fold"``)
    instead of cutting it with an ellipsis, unless a column asks otherwise."""

    def add_column(self, *args, overflow: str = "fold", **kwargs) -> None:
        super().add_column(*args, overflow=overflow, **kwargs)


class OutputError(Exception):
    """An output file or directory could not be written (exit code 3)."""


def hms(seconds: float) -> str:
    """A duration in s as ``h:mm:ss.s`` (``0:01:05.3`` for 65.3 s), rounded to 0.1 s."""
    tenths = round(float(seconds) * 10)
    minutes, tenth_s = divmod(tenths, 600)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{tenth_s // 10:02d}.{tenth_s % 10}"


def plain(text: object) -> str:
    """``text`` as a string that rich's markup shows as it is (for table cells and titles)."""
    return escape(str(text))


def bold(text: object) -> Text:
    """``text`` in bold, never read as markup."""
    return Text(str(text), style="bold")


def writable_folder(folder: str | os.PathLike, what: str = "the results") -> Path:
    """``folder`` once it is known that files can be written there (checked before any work).

    Raises :class:`OutputError` (exit code 3) naming the folder and the reason; nothing is left
    behind (see :func:`controller.io.check_writable_folder`).
    """
    try:
        return check_writable_folder(folder)
    except OSError as exc:
        raise OutputError(f"{folder}: cannot write {what} there ({exc.strerror or exc})") from None


def writable_file(target: str | os.PathLike, what: str = "the output") -> Path:
    """``target`` once its folder is known to be writable and it is not a folder itself."""
    target = Path(target)
    if target.is_dir():
        raise OutputError(f"{target}: is a folder, not a file for {what}")
    writable_folder(target.parent if str(target.parent) else Path("."), what)
    return target
