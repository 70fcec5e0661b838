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
  |ΔS| / ``spindle_accel_rpm_s`` at its start, ΔS from the speed the spindle last reached
  (a feed move reaches its speed, ``M5`` reaches 0; a reversal M3 <-> M4 is 2·S): "spindle";
* ``M0``: ``program_stop_s`` (the operator's restart), "other"; ``M1`` likewise when
  ``optional_stop`` is on, and nothing at all when it is off;
* ``M7``/``M8``/``M9``: ``coolant_s``, "other";
* ``program_start_s`` before the first block and ``program_end_s`` at the end (at M2/M30,
  or after the last block of a program without one), "other".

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


@dataclass(frozen=True, slots=True)
class EventTimes:
    """The machine's non-cutting times, s (rpm/s for the spindle); see the module docstring.

    All 0 (and no spindle wait) by default: no event takes time.
    """

    tool_change_s: float = 0.0
    spindle_accel_rpm_s: float | None = None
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
                  times: EventTimes) -> list[tuple[int, float, float]]:
    """The waits for the spindle: ``(block index, hold s, commanded rpm)`` of each feed move that
    starts with the spindle not at its commanded speed.

    ``feed_move`` (B,) bool: the blocks that cut (G1/G2/G3/spline with length); ``spindle_stop``
    (B,) bool: the M5 EVENT blocks (the spindle is at 0 after them).  Rapids neither wait nor
    change the speed reached.  None without ``spindle_accel_rpm_s``.
    """
    accel = times.spindle_accel_rpm_s
    if accel is None:
        return []
    idx = np.flatnonzero(feed_move | spindle_stop)
    if not idx.size:
        return []
    rpm = np.fromiter((blocks[i].modal.spindle_rpm for i in idx.tolist()), float, idx.size)
    rpm[spindle_stop[idx]] = 0.0
    reached = np.concatenate([[0.0], rpm[:-1]])
    wait = feed_move[idx] & (rpm != reached) & (rpm != 0.0)
    return [(int(i), abs(float(r) - float(p)) / accel, float(r))
            for i, r, p in zip(idx[wait].tolist(), rpm[wait].tolist(), reached[wait].tolist())]
