"""Software limits: does the path stay within the machine's travel?  Path -> excesses.

A controller refuses a block whose path leaves the axis travel between the software limit
switches (Sinumerik alarm 10720 "software limit switch", raised when the block is prepared,
before the axis moves).  Here the whole path is checked before planning, exactly: on the
candidate extreme points of every element (:func:`controller.path.extent.element_extremes`:
line ends, the axis-parallel extremes of arcs, the stationary points of spline curves and
blends), so an arc or a spline that bulges out between two programmed points inside the
travel is caught.  Positions are machine coordinates (the programmed position plus the
active work offset of the machine model's setup, :class:`machine_models.Setup`; with the
default zero offsets they are the program coordinates), as the limits are.

:func:`check_travel` raises :class:`TravelError` at the first element (in path order) that
leaves the travel, or, when the caller allows it, returns the worst excess per axis and side;
:class:`TravelWatch` then counts the IPO set-points beyond the limits while the run goes on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controller.errors import NcProgramError, SourceLocation
from controller.path.extent import element_extremes

AXES = "xyz"
#: Rounding of the path evaluation, mm: an extreme computed beyond a limit by less than this
#: (a circle that touches the limit) is on the limit.  Derived: a few ulps of 1e3 mm
#: coordinates, far below any machine's resolution.
ROUND_MM = 1e-9


@dataclass(frozen=True, slots=True)
class TravelExcess:
    """The worst point of the path beyond one software limit."""

    axis: str  # "x", "y" or "z"
    side: str  # "min" (below min_mm) or "max" (above max_mm)
    value_mm: float  # the path's extreme coordinate on that axis, mm
    limit_mm: float  # the software limit it passes, mm
    s_mm: float  # arc length of the element where the excess is worst (its start), mm
    loc: SourceLocation  # the NC line of that element

    def describe(self) -> str:
        word = "below" if self.side == "min" else "above"
        return (f"the path reaches {self.axis.upper()} {self.value_mm:.6g} mm, {word} the software limit "
                f"{self.side}_mm = {self.limit_mm:g} mm of axis {self.axis.upper()}")


class TravelError(NcProgramError):
    """A block leaves the travel between the software limits (names its NC line)."""


def _outside(points_mm: np.ndarray, limits_mm: np.ndarray) -> np.ndarray:
    """(P, 3, 2) bool: point p is below min (…, 0) or above max (…, 1) of axis i."""
    return np.stack([points_mm < limits_mm[:, 0] - ROUND_MM, points_mm > limits_mm[:, 1] + ROUND_MM], axis=-1)


def _location(path, element: int) -> SourceLocation:
    block = path.blocks[int(path.element_table.first_block[element])]
    return block.loc


def travel_excesses(path, limits_mm: Sequence[tuple[float, float]]) -> tuple[TravelExcess, ...]:
    """The worst excess of each axis and side where ``path`` leaves the travel (empty: none).

    Parameters
    ----------
    path : controller.path.Path
    limits_mm : three (min_mm, max_mm) pairs, for x, y, z
        The software limits, mm (machine coordinates).

    Returns
    -------
    tuple of TravelExcess
        In the order x min, x max, y min, ..., only those passed; ``loc`` is the NC line of
        the element that goes furthest.
    """
    limits = np.asarray(limits_mm, dtype=float).reshape(3, 2)
    lo, hi = path.bounding_box()
    if np.all(lo >= limits[:, 0] - ROUND_MM) and np.all(hi <= limits[:, 1] + ROUND_MM):
        return ()
    points, element = element_extremes(path)
    out = []
    for i, axis in enumerate(AXES):
        column = points[:, i]
        for side in ("min", "max"):
            value = float(column.min() if side == "min" else column.max())
            limit = float(limits[i, 0 if side == "min" else 1])
            if (value < limit - ROUND_MM) if side == "min" else (value > limit + ROUND_MM):
                # the first element in path order that reaches it (a line's end and the next one's start tie)
                e = int(element[np.abs(column - value) <= ROUND_MM].min())
                out.append(TravelExcess(axis, side, value, limit, float(path.element_table.s_start_mm[e]),
                                        _location(path, e)))
    return tuple(out)


def check_travel(path, limits_mm: Sequence[tuple[float, float]], *, allow: bool = False,
                 machine: str = "the machine") -> tuple[TravelExcess, ...]:
    """Refuse a path that leaves the travel, or (``allow``) return its excesses.

    Raises
    ------
    TravelError
        Unless ``allow``: at the first element in path order that passes a limit, naming its
        NC line, the coordinate, the limit and the ways out (``--allow-travel``, ``--set``).
    """
    excesses = travel_excesses(path, limits_mm)
    if not excesses or allow:
        return excesses
    points, element = element_extremes(path)
    limits = np.asarray(limits_mm, dtype=float).reshape(3, 2)
    bad = _outside(points, limits)
    rows = np.flatnonzero(bad.any(axis=(1, 2)))
    first = rows[np.argmin(element[rows])]  # the first element that leaves the travel
    axis, side = (int(v) for v in np.argwhere(bad[first])[0])
    e = int(element[first])
    on_element = rows[element[rows] == e]
    column = points[on_element, axis]
    value = float(column.min() if side == 0 else column.max())
    excess = TravelExcess(AXES[axis], ("min", "max")[side], value, float(limits[axis, side]),
                          float(path.element_table.s_start_mm[e]), _location(path, e))
    name = f"axes.{excess.axis}.{excess.side}_mm"
    raise TravelError(f"{excess.describe()} of {machine} (positions are machine coordinates: program + work offset); "
                      f"--allow-travel reports it as a limit violation instead, --set {name}=... moves the limit",
                      excess.loc)


class TravelWatch:
    """An ``on_chunk`` hook of the cycle loop that counts the set-points beyond the software limits.

    Fed every chunk of set-points in order (any object with ``t_s`` (n,) and ``pos_mm`` (n, 3));
    :meth:`results` gives, per excess, the number of set-points beyond its limit and the time of
    the worst one.
    """

    def __init__(self, excesses: Sequence[TravelExcess]) -> None:
        self.excesses = tuple(excesses)
        self._cycles = [0] * len(self.excesses)
        self._worst: list[tuple[float, float] | None] = [None] * len(self.excesses)  # (beyond mm, t s)

    def __call__(self, rows, actual_mm=None) -> None:
        for k, ex in enumerate(self.excesses):
            i = AXES.index(ex.axis)
            beyond = (ex.limit_mm - rows.pos_mm[:, i]) if ex.side == "min" else (rows.pos_mm[:, i] - ex.limit_mm)
            over = beyond > ROUND_MM
            n = int(np.count_nonzero(over))
            if not n:
                continue
            self._cycles[k] += n
            j = int(np.argmax(beyond))
            if self._worst[k] is None or beyond[j] > self._worst[k][0]:
                self._worst[k] = (float(beyond[j]), float(rows.t_s[j]))

    def results(self) -> tuple[tuple[TravelExcess, int, float], ...]:
        """Per excess: (excess, set-points beyond the limit, time of the worst one s; NaN if the
        set-points never pass it by more than :data:`ROUND_MM`).  The NC line is the excess's own
        (the element that goes furthest: at its end the set-point already counts to the next line)."""
        return tuple((ex, cycles, worst[1] if worst is not None else float("nan"))
                     for ex, cycles, worst in zip(self.excesses, self._cycles, self._worst))
