"""What the reader knows between lines: the modal record, its commit, variables and warnings.

:class:`ReaderState` holds the committed state (position, motion, feed, units,
distance mode, the controller-facing :class:`~controller.nc.blocks.Modal`,
spline and canned-cycle state, variables, loop and call stacks), the current
line's location, and the warnings so far.

Until the commit in step 4 (:mod:`controller.nc.execute`, where the frame
words ``TRANS``/``ATRANS``/``G92`` also set the offset), a line does not change
the committed state: its scalar changes go into ``line_changes`` (read back with :meth:`ReaderState.get`) and
its variable assignments into ``line_vars``; :meth:`ReaderState.commit`
applies them at the end of the block.  So an assignment takes effect at the
end of its block (the RS274NGC rule), and an error found while sorting,
resolving or building the block leaves the state as it was.  (The M codes and
the control statement run after the commit: an error there, such as ``M98``
without ``P``, comes after the line's modal values took effect.)
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

from controller.errors import SourceLocation
from controller.nc.block_error import BlockError
from controller.nc.blocks import Modal, SplineKind, Vec3
from controller.nc.canned import CycleState
from controller.nc.coordinates import ZERO_MM, MachineFrame
from controller.nc.expr import ExprError
from controller.nc.gcodes import Dialect
from controller.nc.source import LineSource
from controller.nc.words import Word

# Motions that continue an open spline curve (meaning -> kind); any other motion ends it.
SPLINE_MOTIONS = {
    "BSPLINE": SplineKind.BSPLINE, "CSPLINE": SplineKind.CSPLINE, "ASPLINE": SplineKind.ASPLINE,
    "G5": SplineKind.CUBIC_BEZIER, "G5.1": SplineKind.QUADRATIC_BSPLINE,
    "NURBS_LCNC": SplineKind.NURBS, "NURBS_FANUC": SplineKind.NURBS,
}
WARNINGS_KEPT_PER_KEY = 10
_R_PARAMETER = re.compile(r"R\d+")


@dataclass(frozen=True, slots=True)
class NcWarning:
    """A word the simulator accepted but does not model (or a doubtful construct)."""

    loc: SourceLocation
    message: str
    word: str = ""


class ReaderState:
    """Committed reader state plus the current line (see the module docstring).

    Parameters
    ----------
    source : LineSource
        The program text (control flow seeks in it).
    dialect : Dialect
        Syntax and word meanings.
    start_mm : (3,) floats
        Position before the first block (machine coordinates, mm).
    frame : MachineFrame, optional
        Work offsets and reference positions (default: all zero).
    """

    __slots__ = (
        "src", "name", "dialect", "iso", "line_no", "line_text",
        "warnings", "_warned", "_warn_message",
        "pos", "offset", "work_offset", "work_name", "work_table", "frame", "motion", "feed_mm_min", "feed_per_rev", "length_scale", "feed_scale", "incremental",
        "arc_center_absolute", "modal", "spindle_rpm", "spindle_direction", "spline_degree", "nurbs_order", "g5_last_pq",
        "spline_open", "spline_kind", "cycle", "retract_to_r", "motion_before_cycle",
        "vars", "declared", "flow_stack", "call_stack", "file_index",
        "line_vars", "line_changes",
    )

    def __init__(self, source: LineSource, dialect: Dialect, start_mm: Vec3 = (0.0, 0.0, 0.0),
                 frame: MachineFrame | None = None):
        self.src = source
        self.name = source.name
        self.dialect = dialect
        self.iso = dialect.iso
        self.line_no = 0  # 1-based number of the line being read
        self.line_text = ""  # its text, as read
        self.warnings: list[NcWarning] = []
        self._warned: dict[str, int] = {}
        self._warn_message: dict[str, str] = {}
        # -- the modal record (committed)
        self.pos: Vec3 = tuple(float(v) for v in start_mm)  # mm, machine coordinates
        self.frame = frame or MachineFrame()
        self.work_table: dict[str, Vec3] = dict(self.frame.work_offsets)  # G10 L2 changes it
        self.work_name = "G54"  # the active work offset (G54 at the start; Sinumerik G500: none)
        self.work_offset: Vec3 = self.work_table.get("G54", ZERO_MM)  # mm: its value
        # mm: the origin added to absolute coordinates: the work offset plus TRANS / ATRANS / G92
        self.offset: Vec3 = self.work_offset
        self.motion = "G0"  # meaning of the modal motion (G group 01, a spline mode or a cycle)
        self.feed_mm_min: float | None = None  # F as programmed: program length units per minute
        self.feed_per_rev = False  # G95
        self.length_scale = 1.0  # mm per programmed length unit
        self.feed_scale = 1.0  # mm per programmed feed length unit (Sinumerik G70 keeps mm feeds)
        self.incremental = False  # G91
        self.arc_center_absolute = False  # LinuxCNC G90.1
        self.modal = Modal()
        self.spindle_rpm = 0.0  # programmed S (rpm), whether the spindle runs or not
        self.spindle_direction = 0  # M3 +1, M4 -1, M5 (and at the start) 0
        self.spline_degree = 3  # BSPLINE SD of the open curve
        self.nurbs_order = 4
        self.g5_last_pq: tuple[float, float] | None = None  # mm: G5 P Q of the previous block
        self.spline_open = False  # the previous block was a point of the current spline curve
        self.spline_kind: SplineKind | None = None  # kind of the open spline curve
        self.cycle: CycleState | None = None  # sticky words of the active canned cycle
        self.retract_to_r = False  # G99 (True) / G98 (False, the default)
        self.motion_before_cycle = "G0"  # group 01 motion restored by G80
        # -- variables and control flow
        self.vars: dict[str, float] = {}
        self.declared: set[str] = set()
        self.flow_stack: list[tuple] = []  # FOR loops: (line of FOR, variable, last value)
        self.call_stack: list[list[int]] = []  # M98: [return line, remaining repeats, sub first line]
        self.file_index = None  # labels and structure of the file, built by controller.nc.flow on a jump
        # -- the current line's changes, applied by commit()
        self.line_vars: dict[str, float] = {}  # variables assigned in this line
        self.line_changes: dict[str, object] = {}  # attribute -> new value

    # ------------------------------------------------------------ the line
    def location(self) -> SourceLocation:
        """Where the current line is (column 1)."""
        return SourceLocation(self.name, self.line_no, 1, self.line_text)

    def warn(self, message: str, column: int = 0, word: str = "", key: str | None = None) -> None:
        """Record a warning on the current line (``column`` 0-based).

        Repeated ones (same ``key``, default the message) are all counted, the
        first :data:`WARNINGS_KEPT_PER_KEY` kept with their lines.
        """
        key = key or message
        count = self._warned.get(key, 0)
        self._warned[key] = count + 1
        self._warn_message.setdefault(key, message)
        if count < WARNINGS_KEPT_PER_KEY:
            self.warnings.append(NcWarning(
                SourceLocation(self.name, self.line_no, column + 1, self.line_text), message, word))

    @property
    def warning_counts(self) -> dict[str, int]:
        """How often each warning message occurred (all occurrences, not only the kept ones)."""
        counts: dict[str, int] = {}
        for key, count in self._warned.items():
            message = self._warn_message[key]
            counts[message] = counts.get(message, 0) + count
        return counts

    def lookup(self, name: str, column: int) -> float:
        """Value of a variable in an expression: this line's assignment, else the committed one.

        ISO ``#`` parameters and Sinumerik ``R`` parameters start at 0; an
        unknown Sinumerik name raises :class:`~controller.nc.expr.ExprError`.
        """
        if name in self.line_vars:
            return self.line_vars[name]
        if name in self.vars:
            return self.vars[name]
        if self.iso:
            if name.startswith("#<"):
                raise ExprError(f"named parameter {name} is not defined", column, name)
            if not name.startswith("#"):
                raise ExprError(f"unexpected word {name} in an expression", column, name)
            number = int(name[1:])
            if 3000 <= number < 4000 or number >= 5000:
                self.warn(f"system variable {name} is not simulated: read as 0", column, name, key=f"sysvar {name}")
            return 0.0
        if _R_PARAMETER.fullmatch(name):
            return 0.0
        raise ExprError(f"unknown variable {name} (not declared with DEF)", column, name)

    # ------------------------------------------------------------ changes
    def get(self, name: str):
        """State value ``name`` as this line has changed it so far (not yet committed)."""
        return self.line_changes.get(name, getattr(self, name))

    def end_spline(self) -> None:
        """This line's motion ends the open spline curve; SD returns to its default 3."""
        changes = self.line_changes
        changes["spline_open"] = False
        changes["spline_kind"] = None
        changes["spline_degree"] = 3

    def commit(self, modal_changes: dict[str, object], motion: str, incremental: bool, length_scale: float,
               feed_scale: float, feed_mm_min: float | None, assigns: list[Word], modal_done: bool = False) -> None:
        """End of the block: the line's modal values become the state, then its assignments.

        ``modal_changes`` are :class:`Modal` field changes (already applied to
        ``self.modal`` when ``modal_done``); the other arguments are the line's
        values of the scalar state; ``assigns`` its ``NAME=value`` words, in
        line order.  A Sinumerik name assigned without ``DEF`` is declared
        (with a warning); ISO ``#3000 = n`` raises the program alarm.
        """
        if not modal_done and modal_changes:
            self.modal = replace(self.modal, **modal_changes)
        if motion != self.motion:
            if motion not in SPLINE_MOTIONS:
                self.end_spline()
            self.motion = motion
        self.incremental = incremental
        self.length_scale = length_scale
        self.feed_scale = feed_scale
        self.feed_mm_min = feed_mm_min
        for attr, value in self.line_changes.items():
            setattr(self, attr, value)
        self.line_changes = {}
        for w in assigns:
            if self.dialect is Dialect.SINUMERIK and w.key not in self.declared and not _R_PARAMETER.fullmatch(w.key):
                self.declared.add(w.key)
                self.warn(f"variable {w.key} is used without DEF: declared implicitly", w.column, w.text,
                          key=f"implicit {w.key}")
            if w.key == "#3000" and self.iso:
                raise BlockError(f"program alarm #3000 = {w.value:g}", w)
            self.vars[w.key] = w.value
