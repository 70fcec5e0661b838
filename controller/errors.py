"""User-facing errors of vcnc.

Everything a user can fix (a bad NC program, a bad machine file, an unreachable
planning constraint) raises a :class:`CncError`.  The CLI prints those as
``file:line:col: error: ...`` with the source line and a caret, and exits with
code 2.  Any other exception is a bug in vcnc and is shown with a traceback.
"""

from __future__ import annotations

from typing import NamedTuple


class SourceLocation(NamedTuple):
    """Where something came from in an NC program (1-based line and column).

    ``text`` is the source line without its line ending; it is kept for error
    display and may be empty for locations made by the code (e.g. inserted
    blends).  (A NamedTuple: one is made per NC line, so it must be cheap.)
    """

    file: str
    line: int
    column: int = 1
    text: str = ""

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


class CncError(Exception):
    """A problem the user can fix.  Shown without a traceback."""

    def render(self) -> str:
        return printable(f"error: {self}")


class NcProgramError(CncError):
    """A bad NC program: carries the location of the offending word."""

    def __init__(self, message: str, loc: SourceLocation, word: str = ""):
        super().__init__(message)
        self.message = message
        self.loc = loc
        self.word = word

    def render(self) -> str:
        return render_located(self.loc, "error", self.message, self.word)


class NcProgramErrors(CncError):
    """Several program errors, collected per block (the first ones are kept)."""

    def __init__(self, errors: list[NcProgramError], total: int):
        self.errors = errors
        self.total = total
        super().__init__(f"{total} error(s) in the NC program")

    def render(self) -> str:
        parts = [e.render() for e in self.errors]
        if self.total > len(self.errors):
            parts.append(f"... and {self.total - len(self.errors)} more error(s) not shown")
        return "\n".join(parts)


class MachineConfigError(CncError):
    """A bad machine model file or ``--set`` override."""


class PlanningError(CncError):
    """The controller cannot plan the program (names the NC line)."""

    def __init__(self, message: str, loc: SourceLocation | None = None):
        super().__init__(message)
        self.message = message
        self.loc = loc

    def render(self) -> str:
        if self.loc is None:
            return printable(f"error: {self.message}")
        return render_located(self.loc, "error", self.message, "")


#: Characters of the source line shown around the column in a message (long lines are cut).
SHOWN_CHARS = 100


def printable(text: str) -> str:
    """``text`` with tabs as spaces and control characters (C0 but the line feed, DEL, C1) as
    U+FFFD, one for one, so user text (file names, NC lines, words) never sends control codes
    to a terminal."""
    return "".join(" " if ch == "\t" else ("\ufffd" if (ch < " " and ch != "\n") or "\x7f" <= ch <= "\x9f" else ch)
                   for ch in text)


def shown_line(text: str, column: int, width: int = SHOWN_CHARS) -> tuple[str, int]:
    """The part of a source line a message shows, and the column (1-based) within it.

    Characters as :func:`printable` shows them (one for one, so the caret stays under its
    word); a line longer than ``width`` is cut to ``width`` characters around ``column``, with ``...`` at a cut end.
    """
    start, end = 0, len(text)
    if len(text) > width:
        start = min(max(0, column - 1 - width // 3), len(text) - width)
        end = start + width
    piece = printable(text[start:end])
    head, tail = ("..." if start > 0 else ""), ("..." if end < len(text) else "")
    return head + piece + tail, column - start + len(head)


def render_located(loc: SourceLocation, kind: str, message: str, word: str) -> str:
    """black-style message: ``file:line:col: kind: message`` + source line + caret."""
    head = printable(f"{loc.file}:{loc.line}:{loc.column}: {kind}: {message}")
    if not loc.text:
        return head
    text, column = shown_line(loc.text, loc.column)
    caret_len = max(1, min(len(word), max(1, len(text) - column + 1))) if word else 1
    return f"{head}\n    {text}\n    {' ' * (column - 1)}{'^' * caret_len}"
