"""Path-stage settings: the few controller choices that shape the geometry.

:class:`PathSettings` is read once from the machine model
(``machine.controller``) and passed down; nothing in ``controller.path`` reads
a global.  The defaults equal the shipped ``kx10`` model, except the machine cycle's event times
(``events``: none by default, kx10 has estimates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from controller.errors import MachineConfigError
from controller.path.events import EventTimes

BSPLINE_KNOT_CONVENTIONS = ("uniform", "chord", "centripetal")

# A motion block whose end is this close to its start moves nowhere: it gets no
# path element (its block begins and ends at the same s).  Far below any
# machine resolution (1 nm) and far above rounding noise of mm coordinates.
ZERO_LENGTH_MM = 1e-9

# Minimum CSPLINE moving-window size: the window's inner end uses the
# not-a-knot condition, which needs four points.
MIN_CSPLINE_WINDOW = 4


@dataclass(frozen=True, slots=True)
class PathSettings:
    """Geometry choices of the controller.

    Attributes
    ----------
    bspline_knots : {"uniform", "chord", "centripetal"}
        BSPLINE knot spacing for blocks without ``PL=``: the per-point parameter
        step is the mean control-polygon leg ("uniform"), the leg length
        ("chord") or ``sqrt(leg * mean leg)`` ("centripetal"); the knots are the
        averages of ``degree`` consecutive point parameters (see
        :mod:`controller.path.bsplines`).
    cspline_window : int
        0: one global cubic-spline solve per CSPLINE curve.  N >= 4: a causal
        moving window of N points per segment (like Sinumerik MD20160
        CUBIC_SPLINE_BLOCKS = 8), see :mod:`controller.path.interpolating`.
    arc_radius_tolerance_mm : float
        Allowed difference between the start and end radius of a G2/G3 with a
        centre (role of Sinumerik MD21000 CIRCLE_ERROR_CONST), mm.  Also the
        slack allowed when a radius-form arc is slightly shorter than half its
        chord, and the allowed gap between the current position and the first
        control point of a Fanuc G6.2 NURBS.
    tangent_tolerance_rad : float
        Joints whose tangent changes by less than this angle are flagged
        tangent-continuous, rad.  Default 1e-3 rad (0.057°): a CAM polyline of
        short blocks with 0.5° corners is *not* tangent-continuous, an arc
        meeting its tangent line is.  Also the angle above which a spline
        curve is split into two elements at an inner knot.
    rounding : bool
        Round corners between G1 lines in G641/G642/G645 (and CYCLE832, LinuxCNC
        ``G64 P``) with the blend of :mod:`controller.path.blend`.  False: every
        rounding mode runs as G64 (knee rule at the corners).
    rounding_tolerance_mm : float
        Contour tolerance ε of G642/G645 corners without ``CTOL=`` (and of G641
        without ``ADIS=``), mm: the blend passes within ε of the corner (role of
        Sinumerik MD33120 PATH_TRANS_POS_TOL / MD33100 COMPRESS_POS_TOL; machine key
        ``controller.rounding_tolerance_mm``).
    events : EventTimes
        The machine cycle's non-cutting times (the machine model's ``[cycle]`` table): the
        hold of each dwell, stop, machine function and spindle wait, see
        :mod:`controller.path.events`.  Default: no time anywhere.
    axis_rapid_mm_s : (3,) floats or None
        Each axis' G0 rate, mm/s, for ``rapid_mode = "dog_leg"`` (None: interpolated G0, one
        straight line per block).
    """

    bspline_knots: str = "chord"
    cspline_window: int = 8
    arc_radius_tolerance_mm: float = 0.01
    tangent_tolerance_rad: float = 1e-3
    rounding: bool = True
    rounding_tolerance_mm: float = 0.01
    events: EventTimes = EventTimes()
    axis_rapid_mm_s: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.bspline_knots not in BSPLINE_KNOT_CONVENTIONS:
            raise MachineConfigError(
                f"bspline_knots = {self.bspline_knots!r}: choose one of "
                + ", ".join(BSPLINE_KNOT_CONVENTIONS)
            )
        if self.cspline_window != 0 and self.cspline_window < MIN_CSPLINE_WINDOW:
            raise MachineConfigError(
                f"cspline_window = {self.cspline_window}: must be 0 (global solve) or at least "
                f"{MIN_CSPLINE_WINDOW}"
            )
        if not (self.arc_radius_tolerance_mm > 0 and math.isfinite(self.arc_radius_tolerance_mm)):
            raise MachineConfigError(
                f"arc_radius_tolerance_mm = {self.arc_radius_tolerance_mm}: must be a positive length"
            )
        if not 0 < self.tangent_tolerance_rad < math.pi / 2:
            raise MachineConfigError(
                f"tangent_tolerance_rad = {self.tangent_tolerance_rad}: must be in (0, pi/2)"
            )
        if not (self.rounding_tolerance_mm > 0 and math.isfinite(self.rounding_tolerance_mm)):
            raise MachineConfigError(
                f"rounding_tolerance_mm = {self.rounding_tolerance_mm}: must be a positive length"
            )

    @classmethod
    def from_machine(cls, machine: Any) -> PathSettings:
        """Settings from a :class:`machine_models.MachineModel` (its ``controller`` section)."""
        c = machine.controller
        dog_leg = getattr(c, "rapid_mode", "interpolated") == "dog_leg"
        return cls(
            bspline_knots=c.bspline_knots,
            cspline_window=int(c.cspline_window),
            arc_radius_tolerance_mm=float(c.arc_radius_tolerance_mm),
            rounding_tolerance_mm=float(c.rounding_tolerance_mm),
            events=EventTimes.from_cycle(getattr(machine, "cycle", None)),
            axis_rapid_mm_s=tuple(float(v) for v in machine.axis_rapid_mm_s) if dog_leg else None,
        )


def resolve_settings(settings: Any) -> PathSettings:
    """Accept ``None`` (defaults), a :class:`PathSettings` or a machine model."""
    if settings is None:
        return PathSettings()
    if isinstance(settings, PathSettings):
        return settings
    if hasattr(settings, "controller"):
        return PathSettings.from_machine(settings)
    raise TypeError(f"expected PathSettings or a MachineModel, got {type(settings).__name__}")
