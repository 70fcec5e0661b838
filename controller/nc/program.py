"""Reading a whole NC program: dialect detection, blocks, warnings, summary.

``read_program(path)`` is the entry point of the reader stage; ``iter_blocks``
is its streaming form (one block at a time, errors raised at the end).
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controller.errors import CncError, NcProgramErrors
from controller.nc.blocks import Block, Motion, Vec3
from controller.nc.coordinates import MachineFrame
from controller.nc.gcodes import Dialect
from controller.nc.expr import MAX_NUMBER
from controller.nc.interpreter import LOOP_LIMIT, Interpreter
from controller.nc.source import LineSource
from controller.nc.state import NcWarning
from controller.perf import paused_gc

_EXTENSIONS = {
    ".mpf": Dialect.SINUMERIK, ".spf": Dialect.SINUMERIK, ".arc": Dialect.SINUMERIK,
    ".ngc": Dialect.LINUXCNC,
}
# Content clues, strongest first: (pattern, dialect, reason)
_CLUES = [
    (re.compile(r"\b(BSPLINE|CSPLINE|ASPLINE|SOFT|BRISK|FFWON|COMPCAD|CYCLE\d+|MSG\s*\(|DEF\s+(REAL|INT))\b|"
                r"^%_N_|\b[XYZIJK]=(AC|IC)\(|\bCR\s*=|\bG(64[12]|645|710|700)\b|^\s*(N\d+\s*)?R\d+\s*=", re.M),
     Dialect.SINUMERIK, "Sinumerik words"),
    (re.compile(r"^\s*O\s*<|#<[A-Z_]|\bG5\.[123]\b|\bG64\s*P|\bG61\.1\b|\(\s*(PRINT|DEBUG|MSG)\s*,", re.M),
     Dialect.LINUXCNC, "LinuxCNC words"),
    (re.compile(r"^\s*O\d+|^:\d+|\bG0?8\s*P[01]\b|\bG0?5\.1\s*Q|#\d+\s*=|\bG10\s*L2|\bG0?6\.2\b", re.M),
     Dialect.FANUC, "ISO/Fanuc words"),
]
SNIFF_LINES = 400


@dataclass(frozen=True, slots=True)
class DialectChoice:
    dialect: Dialect
    reason: str  # "--dialect", "extension .ngc", "content: Sinumerik words", "default"


def detect_dialect(name: str, head: str) -> DialectChoice:
    """Choose the dialect from the file's first lines and its extension.

    Order: Sinumerik or LinuxCNC words in the first lines (a ``.nc`` file with
    ``BSPLINE`` is Sinumerik), then the extension (``.mpf .spf`` Sinumerik,
    ``.ngc`` LinuxCNC), then ISO/Fanuc words (``O1234``, ``#1=``, ``G08 P1``).
    ISO/Fanuc is the default for plain G-code (``.nc``, ``.gcode``, ``.tap``).
    """
    upper = head.upper()
    for pattern, dialect, reason in _CLUES[:2]:
        if pattern.search(upper):
            return DialectChoice(dialect, f"content: {reason}")
    ext = Path(name).suffix.lower()
    if ext in _EXTENSIONS:
        return DialectChoice(_EXTENSIONS[ext], f"extension {ext}")
    pattern, dialect, reason = _CLUES[2]
    if pattern.search(upper):
        return DialectChoice(dialect, f"content: {reason}")
    return DialectChoice(Dialect.FANUC, "default (plain ISO G-code)")


def _head(source: str | Path, data: bytes | None) -> str:
    if data is None:
        with open(source, "rb") as fh:
            raw = b"".join(fh.readline() for _ in range(SNIFF_LINES))
    else:
        raw = b"\n".join(data.splitlines()[:SNIFF_LINES])
    return raw.decode("latin-1")


@dataclass(frozen=True, slots=True)
class NcProgram:
    """A program as read: its blocks (execution order) and what the reader noticed."""

    file: str
    dialect: Dialect
    dialect_reason: str
    blocks: tuple[Block, ...]
    warnings: tuple[NcWarning, ...]
    warning_counts: dict[str, int] = field(default_factory=dict)
    lines_read: int = 0

    def summary(self) -> ProgramSummary:
        return summarize(self)


@dataclass(frozen=True, slots=True)
class ProgramSummary:
    """What ``vcnc check`` prints."""

    blocks_by_motion: dict[str, int]
    feed_min_mm_s: float | None
    feed_max_mm_s: float | None
    bbox_min_mm: Vec3 | None
    bbox_max_mm: Vec3 | None
    units: set[str]


def summarize(program: NcProgram) -> ProgramSummary:
    """Blocks by motion, feed range (mm/s, feed moves only) and bounding box (mm: the block end points
    and the first move's start) of a program."""
    counts: Counter = Counter()
    units = set()
    points, feeds = [], []
    rest = (Motion.DWELL, Motion.STOP, Motion.EVENT)
    for b in program.blocks:
        motion = b.motion
        counts[b.spline.kind.value if b.spline else motion.value] += 1
        units.add(b.modal.units)
        if motion not in rest:
            points.append(b.end_mm)
            if motion is not Motion.RAPID:
                feeds.append(b.feed_mm_s)
    box_lo = box_hi = None
    if points:
        first = next(b.start_mm for b in program.blocks if b.motion not in rest)
        arr = np.array(points + [first])
        box_lo, box_hi = tuple(arr.min(axis=0).tolist()), tuple(arr.max(axis=0).tolist())
    return ProgramSummary(
        blocks_by_motion=dict(counts),
        feed_min_mm_s=min(feeds) if feeds else None,
        feed_max_mm_s=max(feeds) if feeds else None,
        bbox_min_mm=box_lo,
        bbox_max_mm=box_hi,
        units={u.value for u in units},
    )


def _open(source: str | Path, text: str | None, name: str | None) -> tuple[str, bytes | None]:
    if text is not None:
        return name or "<string>", text.encode("utf-8")
    path = Path(source)
    if not path.exists():
        raise CncError(f"{source}: no such file")
    if path.is_dir():
        raise CncError(f"{source}: is a directory, not an NC program")
    return str(source), None


def iter_blocks(
    source: str | Path = "<string>",
    *,
    text: str | None = None,
    dialect: Dialect | str | None = None,
    start_mm: Vec3 = (0.0, 0.0, 0.0),
    frame: MachineFrame | None = None,
    loop_limit: int = LOOP_LIMIT,
) -> Iterator[Block]:
    """Stream the blocks of a program; raises :class:`NcProgramErrors` at the end if any."""
    interp = _interpreter(source, text, dialect, start_mm, frame, loop_limit)[0]
    try:
        yield from interp.run()
    finally:
        interp.src.close()
    if interp.errors:
        raise NcProgramErrors(interp.errors, interp.error_count)


def _start(start_mm) -> Vec3:
    """``start_mm`` as three finite floats (mm), else CncError."""
    try:
        values = tuple(float(v) for v in start_mm)
    except (TypeError, ValueError):
        values = ()
    if len(values) != 3 or not all(abs(v) < MAX_NUMBER for v in values):
        raise CncError(f"start position {tuple(start_mm)!r}: expected three finite numbers x, y, z in mm "
                       f"(at most {MAX_NUMBER:.0e} in magnitude)")
    return values


def _interpreter(source, text, dialect, start_mm, frame=None, loop_limit=LOOP_LIMIT,
                 progress=None) -> tuple[Interpreter, DialectChoice]:
    if not (isinstance(loop_limit, int) and loop_limit >= 0):
        raise CncError(f"loop limit {loop_limit!r}: expected a whole number of lines >= 0")
    start = _start(start_mm)
    name, data = _open(source, text, None if text is None else str(source))
    if isinstance(dialect, str):
        try:
            dialect = Dialect(dialect.lower())
        except ValueError:
            choices = ", ".join(d.value for d in Dialect)
            raise CncError(f"unknown dialect '{dialect}' (choose one of: {choices})") from None
    choice = DialectChoice(dialect, "--dialect") if dialect is not None else detect_dialect(name, _head(name, data))
    return Interpreter(LineSource(name, data), choice.dialect, start, frame, loop_limit=loop_limit,
                       progress=progress), choice


def read_program(
    source: str | Path = "<string>",
    *,
    text: str | None = None,
    dialect: Dialect | str | None = None,
    start_mm: Vec3 = (0.0, 0.0, 0.0),
    frame: MachineFrame | None = None,
    loop_limit: int = LOOP_LIMIT,
    progress: Callable[[int, int, int], None] | None = None,
) -> NcProgram:
    """Read an NC program into fully resolved blocks.

    Parameters
    ----------
    source : path
        The program file (or a name for messages when ``text`` is given).
    text : str, optional
        Program text instead of a file.
    dialect : Dialect or "sinumerik" / "fanuc" / "linuxcnc", optional
        Forces the dialect; by default it is detected (see :func:`detect_dialect`).
    start_mm : (x, y, z)
        Position before the first block, machine coordinates, mm (finite).
    frame : MachineFrame, optional
        Work offsets (G54 …) and reference positions (G28/G30); default all zero, where the
        blocks are in program coordinates.
    loop_limit : int
        Lines the program may execute again in loops before it counts as endless
        (:mod:`controller.nc.interpreter`).
    progress : callable, optional
        ``progress(lines_executed, bytes_read, bytes_total)``, every 65,536 executed lines.

    Raises
    ------
    NcProgramErrors
        With the first 20 errors (file, line, column, word) if the program has any.
    CncError
        A missing file, a folder, an unknown dialect, a bad ``start_mm`` or ``loop_limit``;
        :class:`~controller.nc.source.NotText` for a file that is not text.
    """
    interp, choice = _interpreter(source, text, dialect, start_mm, frame, loop_limit, progress)
    try:
        with paused_gc():  # blocks are acyclic tuples: see controller.perf
            blocks = tuple(interp.run())
    finally:
        interp.src.close()
    if interp.errors:
        raise NcProgramErrors(interp.errors, interp.error_count)
    return NcProgram(
        file=interp.name,
        dialect=choice.dialect,
        dialect_reason=choice.reason,
        blocks=blocks,
        warnings=tuple(interp.warnings),
        warning_counts=interp.warning_counts,
        lines_read=interp.executed,
    )
