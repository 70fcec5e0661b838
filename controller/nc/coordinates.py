"""Programmed coordinates -> absolute program coordinates in mm (the one end-point formula).

An axis value ``v`` (program units: mm or inch) of a block starting at
``current_mm`` becomes

* incremental (G91, ``IC()``): ``current_mm[i] + v * scale``
* absolute (G90, ``AC()``):    ``v * scale + origin_mm[i]``

where ``scale`` is mm per program unit (1, or 25.4 for G20/G70/G700) and
``origin_mm`` the offset of the program origin: the active work offset (G54 … G59, from the
machine's setup, :class:`MachineFrame`, or set by ``G10 L2``) plus the programmable offset
(``TRANS``/``ATRANS``/``G92``); zero for machine coordinates ``G53``/``G153``/``SUPA``.  So
the blocks are in machine coordinates; with the default zero work offsets those are the
program coordinates.  An axis not
programmed keeps ``current_mm[i]``.  Arc centres (I J K) use the same formula
with "incremental" meaning relative to the arc's start.

:func:`target_mm` is the formula itself; the plain-line fast path calls it
directly.  :func:`words_target_mm` applies it to scanned words, where an
``AC()``/``IC()`` word overrides the modal distance mode for its axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from controller.nc.blocks import Vec3
from controller.nc.words import Word

#: Work offset names, in ``G10 L2 P<n>`` order (P1 = G54 … P6 = G59).
WORK_OFFSETS = ("G54", "G55", "G56", "G57", "G58", "G59")
ZERO_MM: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class MachineFrame:
    """Where the part sits on the machine, as the reader needs it (machine coordinates, mm).

    ``work_offsets``: name ("G54" …) -> the machine position of that program zero (missing:
    zero); G54 is active at the program start.  ``home_mm``: the G28 reference position,
    ``g30_mm``: the G30 (second) reference position.  The default frame is all zero, where
    machine and program coordinates are the same.
    """

    work_offsets: dict[str, Vec3] = field(default_factory=dict)
    home_mm: Vec3 = ZERO_MM
    g30_mm: Vec3 = ZERO_MM

    @classmethod
    def from_setup(cls, setup) -> MachineFrame:
        """From a machine model's ``setup`` (:class:`machine_models.Setup`, duck-typed)."""
        return cls({name: tuple(map(float, v)) for name, v in setup.work_offsets},
                   tuple(map(float, setup.home_mm)), tuple(map(float, setup.g30_mm)))


def target_mm(current_mm: Vec3, x: float | None, y: float | None, z: float | None, scale: float,
              origin_mm: Vec3, incremental: bool) -> Vec3:
    """End point (mm) of a move to the programmed ``x, y, z`` (program units, None: not programmed).

    Parameters
    ----------
    current_mm : (3,) floats
        Where the block starts, absolute program coordinates in mm.
    x, y, z : float or None
        Programmed axis values in program units.
    scale : float
        mm per program unit.
    origin_mm : (3,) floats
        Program origin offset in mm (added to absolute values only).
    incremental : bool
        True: the values are increments from ``current_mm``.
    """
    if incremental:
        return (current_mm[0] + x * scale if x is not None else current_mm[0],
                current_mm[1] + y * scale if y is not None else current_mm[1],
                current_mm[2] + z * scale if z is not None else current_mm[2])
    return (x * scale + origin_mm[0] if x is not None else current_mm[0],
            y * scale + origin_mm[1] if y is not None else current_mm[1],
            z * scale + origin_mm[2] if z is not None else current_mm[2])


def words_target_mm(current_mm: Vec3, words: tuple[Word | None, Word | None, Word | None], scale: float,
                    origin_mm: Vec3, incremental: bool) -> Vec3:
    """:func:`target_mm` for the (x, y, z) axis ``words`` (None: not programmed).

    ``incremental`` is the modal mode; a word written ``AC(..)`` is absolute and
    one written ``IC(..)`` incremental whatever the mode.  The axes are
    independent, so the incremental ones are resolved first and the absolute
    ones on top (the same arithmetic per axis).
    """
    inc = [None, None, None]
    absolute = [None, None, None]
    for i, w in enumerate(words):
        if w is not None:
            if (incremental and w.mode != "AC") or w.mode == "IC":
                inc[i] = w.value
            else:
                absolute[i] = w.value
    relative = target_mm(current_mm, inc[0], inc[1], inc[2], scale, origin_mm, True)
    return target_mm(relative, absolute[0], absolute[1], absolute[2], scale, origin_mm, False)
