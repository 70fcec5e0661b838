"""The machine cycle on the path: events where the set-point is held, with their times.

An event is something that happens at one s without motion (:class:`~controller.path.path.PathEvent`).
Its ``dwell_s`` is how long the set-point is held there (the IPO stage turns it into held
cycles, :func:`controller.ipo.setpoints.dwells`) and its ``category`` says what the time is
for in ``cycle_time_by_category_s`` (:data:`CATEGORIES`).  The times come from the machine
model's ``[cycle]`` table through :class:`EventTimes`:

* ``G4`` (and the P dwell of G82/G89/G84/G74): its programmed time, category "dwell";
* ``M6`` tool change: ``tool_change_s``, "tool_change";
* ``M5``: ``spindle_stop_s``, "spindle"; each spindle reversal of a G84/G74 tapping cycle
  (at the hole bottom and back at R): ``tapping_reversal_s``, "spindle";
* the first feed move (G1/G2/G3/spline, not G0) after ``M3``/``M4`` or an ``S`` change waits
  |ΔS| / ``spindle_accel_rpm_s`` + ``spindle_settle_s`` at its start, ΔS from the speed the
  spindle last reached (a feed move reaches its speed, ``M5`` reaches 0; a reversal M3 <-> M4
  is 2·S): "spindle".  With ``spindle_wait = "next_move"`` the first move of any kind (G0 too)
  after the block that changed the speed waits, for the speed commanded before it (the block
  with the ``M3``/``S`` word moves at once, the spindle running up meanwhile; a controller that
  checks "speed reached" before the next block, as the NIST Hurco's logs show);
* ``M0``: ``program_stop_s`` (the operator's restart), "other"; ``M1`` likewise when
  ``optional_stop`` is on, and nothing at all when it is off;
* ``M7``/``M8``/``M9``: ``coolant_s``, "other";
* ``program_start_s`` before the first block (its held set-points carry line
  :data:`PROGRAM_START_LINE` = 0, no line of the file: the time from cycle start to the first
  block, as MTConnect logs count it) and ``program_end_s`` at the end (at M2/M30, or after
  the last block of a program without one), "other".

A machine function whose time is 0 is no event: the path does not stop there (the EVENT
block then counts as a zero-length block), so a machine without ``[cycle]`` times gives
the path of a program without those words.  ``M0``, ``M2``/``M30`` and ``M1`` with the switch
on are stops whatever their time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from controller.nc.blocks import Block, Motion
from controller.nc.canned import REVERSAL

#: The categories of ``cycle_time_by_category_s``: moving rows are "feed" or "rapid", held rows
#: take their event's category.
CATEGORIES = ("feed", "rapid", "tool_change", "spindle", "dwell", "other")
#: Machine functions of EVENT blocks -> (EventTimes field, category).
MACHINE_FUNCTIONS = {
    "M6": ("tool_change_s", "tool_change"), "M5": ("spindle_stop_s", "spindle"),
    REVERSAL: ("tapping_reversal_s", "spindle"),
    "M7": ("coolant_s", "other"), "M8": ("coolant_s", "other"), "M9": ("coolant_s", "other"),
}
_END_CODES = ("M2", "M02", "M30")
#: NC line of the program start's hold: 0, before the first line of the file.
PROGRAM_START_LINE = 0


@dataclass(frozen=True, slots=True)
class EventTimes:
    """The machine's non-cutting times, s (rpm/s for the spindle); see the module docstring.

    All 0 (and no spindle wait) by default: no event takes time.
    """

    tool_change_s: float = 0.0
    spindle_accel_rpm_s: float | None = None
    spindle_settle_s: float = 0.0
    spindle_wait: str = "feed"
    spindle_stop_s: float = 0.0
    program_stop_s: float = 0.0
    optional_stop: bool = False
    coolant_s: float = 0.0
    program_start_s: float = 0.0
    program_end_s: float = 0.0
    tapping_reversal_s: float = 0.0

    @classmethod
    def from_cycle(cls, cycle: Any) -> EventTimes:
        """From a machine model's ``cycle`` (:class:`machine_models.CycleTimes`); None: no times."""
        if cycle is None:
            return cls()
        return cls(**{name: getattr(cycle, name) for name in cls.__dataclass_fields__})

    def block_hold(self, block: Block) -> tuple[str, float, str] | None:
        """(kind, hold s, category) of the event a DWELL/STOP/EVENT block makes, or None for none."""
        motion = block.motion
        if motion is Motion.DWELL:
            return "dwell", block.dwell_s, "dwell"
        code = block.stop_code.upper()
        if motion is Motion.STOP:
            if code in _END_CODES:
                return "program_end", self.program_end_s, "other"
            return "stop", self.program_stop_s if code in ("M0", "M00") else 0.0, "other"
        if code in ("M1", "M01"):
            return ("stop", self.program_stop_s, "other") if self.optional_stop else None
        field_name, category = MACHINE_FUNCTIONS.get(code, ("", "other"))
        seconds = getattr(self, field_name) if field_name else 0.0
        return ("machine", seconds, category) if seconds > 0 else None


def spindle_waits(blocks, feed_move: np.ndarray, spindle_stop: np.ndarray,
                  times: EventTimes, rapid_move: np.ndarray | None = None) -> list[tuple[int, float, float]]:
    """The waits for the spindle: ``(block index, hold s, commanded rpm)`` of each move that
    starts with the spindle not at the speed it must have (module docstring).

    ``feed_move`` (B,) bool: the blocks that cut (G1/G2/G3/spline with length); ``rapid_move``
    (B,) bool: the G0 blocks with length (used with ``spindle_wait = "next_move"`` only);
    ``spindle_stop`` (B,) bool: the M5 EVENT blocks (the spindle is at 0 after them).  With
    ``"feed"`` rapids neither wait nor change the speed reached, and a feed move needs its own
    block's speed; with ``"next_move"`` every move needs the speed commanded before its block.
    The hold is |ΔS| / ``spindle_accel_rpm_s`` + ``spindle_settle_s``.  None without
    ``spindle_accel_rpm_s``.
    """
    accel = times.spindle_accel_rpm_s
    if accel is None:
        return []
    next_move = times.spindle_wait == "next_move"
    moves = feed_move | rapid_move if next_move and rapid_move is not None else feed_move
    idx = np.flatnonzero(moves | spindle_stop)
    if not idx.size:
        return []
    own = idx - 1 if next_move else idx  # the block whose commanded speed the move needs
    rpm = np.fromiter((blocks[i].modal.spindle_rpm if i >= 0 else 0.0 for i in own.tolist()), float, idx.size)
    rpm[spindle_stop[idx]] = 0.0
    reached = np.concatenate([[0.0], rpm[:-1]])
    wait = moves[idx] & (rpm != reached) & (rpm != 0.0)
    settle = times.spindle_settle_s
    return [(int(i), abs(float(r) - float(p)) / accel + settle, float(r))
            for i, r, p in zip(idx[wait].tolist(), rpm[wait].tolist(), reached[wait].tolist())]
