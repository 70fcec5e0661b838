"""The reader's driver: lines -> :class:`~controller.nc.blocks.Block` objects (streaming), errors collected.

Per line, in grbl's named steps:

1. **Scan** the line into words (:mod:`controller.nc.words`), or take a plain
   line or arc straight to its block (:mod:`controller.nc.fast_path`).
2. **Sort** the words by job (:mod:`controller.nc.sorting`), rejecting
   duplicates and conflicts.
3. **Resolve** them into the line's next modal values (:mod:`controller.nc.resolve`):
   units, distance mode, frames, path control, feed.
4. **Execute**: build the block(s) (:mod:`controller.nc.motion_blocks`), commit
   the modal state, M codes, control flow (:mod:`controller.nc.execute`).

A line with an error (:class:`~controller.nc.block_error.BlockError`) makes no
block and, when the error is found before step 4's commit, changes no state
(see :mod:`controller.nc.state`); the driver records the error at the line and
goes on, so up to :data:`MAX_ERRORS` errors are reported at once.  Control flow
(jumps, loops, subprograms) seeks in the :class:`~controller.nc.source.LineSource`.

Endless loops
-------------
The reader is deterministic: what it does from a line on depends only on that line and
the reader state (position, modal values, variables, loop and call stacks).  So when a
jump back (``GOTOB``, ``ENDWHILE``, ``GOTO`` to an earlier line, a subprogram repeat)
arrives at the same line in the same state as an earlier jump back, the program repeats
forever: that is an error at once (Brent's cycle detection over the states at the jumps
back, so it costs one comparison per jump and keeps one saved state).  A loop whose state
keeps changing (a counter without an end) is stopped by the **loop limit**: at most
``loop_limit`` lines may be executed again (beyond the lines of the file; default
:data:`LOOP_LIMIT`), and the error names the last jump back.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator

from controller.errors import NcProgramError, SourceLocation
from controller.nc.block_error import BlockError, ProgramEnd
from controller.nc.blocks import Block, Motion, PathMode, Vec3
from controller.nc.coordinates import target_mm
from controller.nc.execute import execute
from controller.nc.expr import MAX_NUMBER, ExprError
from controller.nc.fast_path import (
    ARC_LINE, CANON_LINE, FAST_LINE, FAST_WORD, PLAIN_MOTIONS, plain_arc, plain_groups,
)
from controller.nc.gcodes import Dialect
from controller.nc.resolve import resolve
from controller.nc.sorting import sort_words
from controller.nc.source import LineSource
from controller.nc.state import NcWarning, ReaderState
from controller.nc.words import ADDR, ASCII_UPPER, ScanError, Word, checked_number, scan_line
from controller.units import S_PER_MIN

MAX_ERRORS = 20  # errors kept (all are counted)
#: Lines a program may execute again (loop passes, subprogram repeats) before the reader calls
#: it an endless loop: a simulator setting, not a controller one (a real controller runs on).
#: The limit is a count, not a time, so the result does not depend on the machine; 25,000 keeps
#: an expression-heavy counter loop under the 2 s of issue 16 (the reader's rates are in
#: tests/benchmarks/RESULTS.md), and no program of the corpus executes more than 5,000 lines
#: again.  Longer loops raise it (``--loop-limit``).
LOOP_LIMIT = 25_000
#: Lines between two calls of the ``progress`` callback of :class:`Interpreter`.
PROGRESS_LINES = 1 << 16
#: Reader state that decides nothing about what the program does next (messages, the
#: current line's text and scratch values, the file's index): left out of the loop check.
_NOT_STATE = ("src", "name", "dialect", "iso", "line_no", "line_text", "warnings", "_warned", "_warn_message",
              "file_index", "line_vars", "line_changes")
_FIRST = ("vars", "pos", "flow_stack", "call_stack")  # what a loop changes most often: compared first
_STATE_SLOTS = _FIRST + tuple(name for name in ReaderState.__slots__ if name not in _NOT_STATE + _FIRST)


class Interpreter:
    """Streaming NC interpreter for one program.

    Parameters
    ----------
    source : LineSource
        The program text.
    dialect : Dialect
        Syntax and word meanings.
    start_mm : (3,) floats
        Position before the first block (machine coordinates, mm).
    frame : MachineFrame, optional
        Work offsets and reference positions (:class:`~controller.nc.coordinates.MachineFrame`).
    loop_limit : int
        Lines the program may execute again before it is an endless loop (see the module
        docstring).
    progress : callable, optional
        ``progress(lines_executed, bytes_read, bytes_total)`` every :data:`PROGRESS_LINES`
        executed lines.

    After :meth:`run`: ``errors`` (the first :data:`MAX_ERRORS`),
    ``error_count`` (all), ``warnings``, ``warning_counts``, ``executed``
    (lines executed, loops counted each time).
    """

    def __init__(self, source: LineSource, dialect: Dialect, start_mm: Vec3 = (0.0, 0.0, 0.0), frame=None, *,
                 loop_limit: int = LOOP_LIMIT, progress: Callable[[int, int, int], None] | None = None):
        self.src = source
        self.name = source.name
        self.state = ReaderState(source, dialect, start_mm, frame)
        self.errors: list[NcProgramError] = []
        self.error_count = 0
        self.executed = 0
        self.loop_limit = loop_limit
        self.progress = progress
        self._next_progress = PROGRESS_LINES if progress is not None else None
        self._next_check = 0  # executed-line count of the next checkpoint (_checkpoint)
        self._last_jump: tuple[int, str, int] | None = None  # (line, text, target line) of the last jump back
        self._saved_state: tuple | None = None  # Brent's saved state at a jump back
        self._power = 1
        self._steps = 0

    @property
    def warnings(self) -> list[NcWarning]:
        return self.state.warnings

    @property
    def warning_counts(self) -> dict[str, int]:
        return self.state.warning_counts

    def run(self) -> Iterator[Block]:
        """Yield the blocks of the program in execution order."""
        src, state, name = self.src, self.state, self.name
        read_line = src.read_line
        canon, arc_line = CANON_LINE.fullmatch, ARC_LINE.fullmatch
        fast_line, fast_words = FAST_LINE.fullmatch, FAST_WORD.findall
        plain_motion, target = PLAIN_MOTIONS.get, target_mm
        rapid, linear, exact_stop = Motion.RAPID, Motion.LINEAR, PathMode.EXACT_STOP
        new_tuple = tuple.__new__  # builds the Block / SourceLocation NamedTuples without their Python __new__
        iso = state.iso
        big = MAX_NUMBER
        while True:
            text = read_line()
            if text is None:
                return
            line_no = src.next_index  # the number of the line just read
            self.executed += 1
            if self.executed >= self._next_check and self._checkpoint(line_no, text):
                return
            state.line_no = line_no
            state.line_text = text
            # step 1 for plain lines and arcs (see controller.nc.fast_path); CANON_LINE and ARC_LINE
            # match upper-case text only, so ``text`` is its own upper-case form
            m = canon(text)
            if m is not None:
                plain = m.groups()
            else:
                plain = None
                if iso:
                    m = arc_line(text)
                    if m is not None and _plain_numbers(m.groups()):
                        block = plain_arc(state, *m.groups())
                        if block is not None:
                            yield block
                            continue
                upper = text.upper() if text.isascii() else text.translate(ASCII_UPPER)
                if fast_line(upper):
                    plain = plain_groups(fast_words(upper))
            if plain is not None and not (state.spline_open or state.feed_per_rev):
                # a plain line: the general path's decisions and commit for [N] [G0|G1] [X] [Y] [Z] [F]
                n, g, x, y, z, f = plain
                motion = state.motion if g is None else plain_motion(g)
                if motion == "G0" or motion == "G1":
                    fx = None if x is None else float(x)
                    fy = None if y is None else float(y)
                    fz = None if z is None else float(z)
                    feed_mm_min = state.feed_mm_min if f is None else float(f)
                    moves = x is not None or y is not None or z is not None
                    # numbers outside the NC value range (words.MAX_NUMBER) go the general way, which reports them
                    if ((f is None or 0 < feed_mm_min < big) and not (moves and motion == "G1" and feed_mm_min is None)
                            and (fx is None or -big < fx < big) and (fy is None or -big < fy < big)
                            and (fz is None or -big < fz < big) and (n is None or len(n) < 10)):
                        state.motion = motion
                        state.feed_mm_min = feed_mm_min
                        if not moves:
                            continue
                        cur = state.pos
                        end = target(cur, fx, fy, fz, state.length_scale, state.offset, state.incremental)
                        state.pos = end
                        modal = state.modal
                        yield new_tuple(Block, (
                            new_tuple(SourceLocation, (name, line_no, 1, text)), rapid if motion == "G0" else linear,
                            cur, end, (feed_mm_min or 0.0) * state.feed_scale / S_PER_MIN, modal, None, None, 0.0,
                            modal.path_mode is exact_stop, None if n is None else int(float(n)), ""))
                        continue
            # everything else: steps 1-4 on words
            try:
                block = self._read_line(text)
            except BlockError as exc:
                self._record(exc.message, line_no, exc.column, text, exc.text)
                continue
            except ProgramEnd as stop:
                yield from stop.blocks
                return
            if block is not None:
                if isinstance(block, list):
                    yield from block
                else:
                    yield block
            if src.next_index < line_no and self._jumped_back(line_no, text):  # a jump to this line or before
                return

    # ------------------------------------------------------------ endless loops, progress
    def _checkpoint(self, line_no: int, text: str) -> bool:
        """Progress report and loop limit (every :data:`PROGRESS_LINES` lines, or when the
        executed lines pass the lines of the file by the loop limit); True: stop reading."""
        src = self.src
        if self._next_progress is not None and self.executed >= self._next_progress:
            self._next_progress += PROGRESS_LINES
            self.progress(self.executed, src.bytes_read, src.bytes_total)
        # every line read for the first time is known: more executions than that are repeats
        if self.executed > src.lines_known + self.loop_limit:
            jump_line, jump_text, target = self._last_jump or (line_no, text, line_no)
            self._record(f"endless loop? more than {self.loop_limit} lines executed again (the loop back to line "
                         f"{target}); a longer program raises the limit (--loop-limit)", jump_line, 0, jump_text,
                         jump_text.strip())
            return True
        limit = src.lines_known + self.loop_limit + 1
        self._next_check = limit if self._next_progress is None else min(limit, self._next_progress)
        return False

    def _jumped_back(self, line_no: int, text: str) -> bool:
        """A jump back from ``line_no``: True (and an error) if the program arrives at the same
        line in the same state as at an earlier jump back (Brent's cycle detection)."""
        target = self.src.next_index + 1
        self._last_jump = (line_no, text, target)
        saved = self._saved_state
        if saved is not None and saved[:2] == (line_no, target) and _same_state(self.state, saved[2]):
            self._record(f"endless loop: the jump back to line {target} comes again with the same position, "
                         f"variables and modal state, so the program would repeat forever", line_no, 0, text,
                         text.strip())
            return True
        self._steps += 1
        if self._steps >= self._power:
            self._saved_state = (line_no, target, _saved_state(self.state))
            self._power *= 2
            self._steps = 0
        return False

    def _record(self, message: str, line_no: int, column: int, text: str, word: str) -> None:
        """Record an error at ``column`` (0-based) of line ``line_no``."""
        self.error_count += 1
        if len(self.errors) < MAX_ERRORS:
            self.errors.append(NcProgramError(message, SourceLocation(self.name, line_no, column + 1, text), word))

    def _read_line(self, text: str) -> Block | list[Block] | None:
        """Steps 1-4 of the general path for one line."""
        state = self.state
        upper = text.translate(ASCII_UPPER)
        if upper.lstrip().startswith("/"):
            stripped = upper.lstrip()
            state.warn("block skip '/' is assumed switched off: the block is executed",
                       len(upper) - len(stripped), "/", key="block skip")
            upper = upper.replace("/", " ", 1)
        if FAST_LINE.fullmatch(upper):  # letter+number words only: no scanner needed
            try:
                words = [Word(ADDR, m.group(1), checked_number(m.group(2), m.start()), m.start(), m.group(0))
                         for m in FAST_WORD.finditer(upper)]
            except ScanError as exc:
                raise BlockError(exc.message, column=exc.column, text=exc.word) from None
        else:
            try:
                words = scan_line(upper, state.iso, state.lookup)
            except ScanError as exc:
                raise BlockError(exc.message, column=exc.column, text=exc.word) from None
        if not words:
            return None
        try:
            return execute(state, resolve(state, sort_words(words, state)))
        except ExprError as exc:
            raise BlockError(exc.message, column=exc.column, text=exc.word) from None
        finally:
            state.line_vars = {}
            state.line_changes = {}



def _plain_numbers(texts: tuple[str | None, ...]) -> bool:
    """Whether the number texts of a fast-path line are all within the NC value range (else the
    general path reads the line and reports the number)."""
    return all(t is None or len(t) < 10 or abs(float(t)) < MAX_NUMBER for t in texts)


#: Types whose values never change once made (kept as they are in a saved state).
_IMMUTABLE = frozenset({type(None), bool, int, float, str, tuple, frozenset})


def _by_value(value: object) -> bool:
    """A slotted object without value comparison (such as the canned-cycle state): compared
    by its slot values."""
    kind = type(value)
    return kind.__eq__ is object.__eq__ and hasattr(kind, "__slots__")


def _slot_values(value: object) -> tuple:
    return (type(value), tuple(getattr(value, slot, None) for slot in type(value).__slots__))


def _saved_state(state: ReaderState) -> tuple:
    """A copy of everything in ``state`` that decides what the program does next.

    Containers are deep copies; an object that compares only by identity is copied too, so it
    never equals the live one (an unknown kind of state can never make a false endless loop).
    """
    out = []
    for name in _STATE_SLOTS:
        value = getattr(state, name)
        if type(value) in _IMMUTABLE:
            out.append(value)
        elif _by_value(value):
            out.append(_slot_values(value))
        else:
            out.append(copy.deepcopy(value))
    return tuple(out)


def _same_state(state: ReaderState, saved: tuple) -> bool:
    """Whether ``state`` equals a :func:`_saved_state` copy (stops at the first difference)."""
    for name, old in zip(_STATE_SLOTS, saved):
        value = getattr(state, name)
        if not (_slot_values(value) == old if _by_value(value) else value == old):
            return False
    return True
