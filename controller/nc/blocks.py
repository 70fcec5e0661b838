"""NC reader output types: fully resolved blocks.

Every :class:`Block` is in absolute coordinates in mm (the machine frame: program
coordinates plus the active work offset, see :mod:`controller.nc.coordinates`), with the
feed in mm/s, whatever the program wrote (G20/G70 inches, G91 incremental, ``IC()``,
``#`` variables, expressions).  Modal state that matters to the controller
(plane, path-control mode, SOFT/BRISK, feedforward, compressor, tolerances,
spline boundary conditions) is carried in a shared :class:`Modal` object: a new
object is made only when something modal changes, so a 169k-block program costs
one small object per block, not per state.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import NamedTuple

from controller.errors import SourceLocation

Vec3 = tuple[float, float, float]


class Motion(Enum):
    """What a block makes the machine do."""

    RAPID = "G0"
    LINEAR = "G1"
    ARC_CW = "G2"
    ARC_CCW = "G3"
    SPLINE = "SPLINE"  # one point of a spline curve; see Block.spline
    DWELL = "G4"  # stand still for Block.dwell_s
    STOP = "STOP"  # M0/M2/M30: the path stops (programmed stop or end)
    EVENT = "EVENT"  # a machine function at the current position: Block.stop_code (M6, M5, M8, M1 ...)


class Plane(Enum):
    """Working plane: (first axis, second axis, normal axis) indices into (x, y, z)."""

    XY = (0, 1, 2)  # G17
    ZX = (2, 0, 1)  # G18 (first axis Z, second X, as ISO defines the G18 arc sense)
    YZ = (1, 2, 0)  # G19

    @property
    def axes(self) -> tuple[int, int, int]:
        return self.value


class PathMode(Enum):
    """Path control at block joints (Sinumerik group 10 / ISO G61/G64)."""

    EXACT_STOP = "G60"  # modal exact stop (G60, G61): v = 0 at every joint
    CONTINUOUS = "G64"  # continuous path, knee rule at non-tangent joints
    ROUND_DISTANCE = "G641"  # rounding within ADIS
    ROUND_TOLERANCE = "G642"  # rounding within the axis/contour tolerance (G642, G643, G644)
    ROUND_TANGENT = "G645"  # G642 + rounding of tangential joints with curvature jumps


class Dynamics(Enum):
    """Path acceleration strategy (Sinumerik group 21)."""

    SOFT = "SOFT"  # jerk-limited
    BRISK = "BRISK"  # acceleration steps, no jerk limit
    DRIVE = "DRIVE"  # acceleration reduced at high speed; planned like BRISK here


class Compressor(Enum):
    """Sinumerik compressor (group 30): combines short G1 blocks into polynomials."""

    OFF = "COMPOF"
    COMPON = "COMPON"
    COMPCURV = "COMPCURV"
    COMPCAD = "COMPCAD"


class SplineKind(Enum):
    """Spline interpolation families."""

    BSPLINE = "BSPLINE"  # Sinumerik: programmed points are control points
    CSPLINE = "CSPLINE"  # Sinumerik: cubic spline through the points
    ASPLINE = "ASPLINE"  # Sinumerik: Akima spline through the points
    CUBIC_BEZIER = "G5"  # LinuxCNC G5: cubic Bezier per block (I J P Q)
    QUADRATIC_BSPLINE = "G5.1"  # LinuxCNC G5.1: quadratic per block (I J)
    NURBS = "NURBS"  # LinuxCNC G5.2/G5.3 or Fanuc G6.2


class SplineBoundary(Enum):
    """Start/end condition of CSPLINE and ASPLINE (BAUTO/BNAT/BTAN, EAUTO/ENAT/ETAN)."""

    AUTO = "AUTO"  # no condition (not-a-knot style)
    NATURAL = "NAT"  # zero curvature
    TANGENT = "TAN"  # tangent to the previous / next block (default)


class DistanceMode(Enum):
    ABSOLUTE = "G90"
    INCREMENTAL = "G91"


class Units(Enum):
    MM = "mm"
    INCH = "inch"


@dataclass(frozen=True, slots=True)
class Modal:
    """Modal state that the controller stages need, shared between blocks.

    Lengths in mm.  ``None`` means "the machine model's default".
    """

    plane: Plane = Plane.XY
    path_mode: PathMode = PathMode.CONTINUOUS
    dynamics: Dynamics = Dynamics.SOFT
    feedforward: bool | None = None  # FFWON/FFWOF; None: machine default
    compressor: Compressor = Compressor.OFF
    rounding_distance_mm: float | None = None  # ADIS= (G641)
    contour_tolerance_mm: float | None = None  # CTOL=, CYCLE832 tol, LinuxCNC G64 P
    orientation_tolerance_deg: float | None = None  # OTOL= (recorded; 3-axis ignores it)
    lookahead: bool = True  # Fanuc G08 P1/P0 (advanced preview); True by default
    spline_begin: SplineBoundary = SplineBoundary.TANGENT
    spline_end: SplineBoundary = SplineBoundary.TANGENT
    units: Units = Units.MM  # as programmed (informational: blocks are always in mm)
    distance: DistanceMode = DistanceMode.ABSOLUTE  # as programmed (informational)
    spindle_rpm: float = 0.0  # commanded spindle speed: +S with M3, -S with M4, 0 stopped (M5, or no M3/M4 yet)


@dataclass(frozen=True, slots=True)
class ArcData:
    """Circle parameters of a G2/G3 block (absolute mm, in ``Block.modal.plane``).

    Exactly one of ``center_mm`` (from I J K, incremental or AC) and
    ``radius_mm`` (from CR= or R; negative: the arc longer than 180°) is set.
    The path stage resolves and checks them.
    """

    center_mm: Vec3 | None
    radius_mm: float | None
    turns: int = 0  # extra full turns (Sinumerik TURN=, LinuxCNC P-1)


@dataclass(frozen=True, slots=True)
class SplineData:
    """Per-block spline data.  Consecutive SPLINE blocks of one kind form one curve.

    ``degree``: BSPLINE ``SD`` (3 default), NURBS order - 1.
    ``weight``: BSPLINE ``PW``, NURBS ``P`` (LinuxCNC) or ``R`` (Fanuc); 1.0 default.
    ``knot_interval_mm``: BSPLINE ``PL`` (None: the machine's knot convention).
    ``knot``: Fanuc G6.2 ``K`` (None elsewhere).
    ``has_point``: False for a knot-only G6.2 block (trailing ``K`` values).
    ``control_mm``: LinuxCNC G5/G5.1 inner control points (absolute mm).
    ``starts_curve``: True on the first block of a new spline curve (the
    curve starts at ``Block.start_mm``).
    """

    kind: SplineKind
    degree: int = 3
    weight: float = 1.0
    knot_interval_mm: float | None = None
    knot: float | None = None
    has_point: bool = True
    control_mm: tuple[Vec3, ...] = ()
    starts_curve: bool = False


class Block(NamedTuple):
    """One executable NC block, fully resolved (immutable).

    A ``NamedTuple`` rather than a frozen dataclass: a program makes one per NC
    line, and a tuple is the cheapest immutable record to build (the plain-line
    fast path builds it with ``tuple.__new__``, so the field order is part of
    the contract).

    start_mm, end_mm : absolute coordinates (x, y, z) in mm, in the machine frame: the
        programmed position plus the active work offset (G54 …; zero by default) and
        programmable offset (TRANS, G92), or the machine coordinates of G53/SUPA/G28.
    feed_mm_s : programmed path feed in mm/s (modal F); RAPID blocks run at the
        machine's rapid rate instead.
    exact_stop : True when the path must stop at the end of this block (G9, or
        G60/G61 mode).  Stops before DWELL/STOP blocks are the planner's job.
    """

    loc: SourceLocation
    motion: Motion
    start_mm: Vec3
    end_mm: Vec3
    feed_mm_s: float
    modal: Modal
    arc: ArcData | None = None
    spline: SplineData | None = None
    dwell_s: float = 0.0
    exact_stop: bool = False
    block_number: int | None = None  # N word
    stop_code: str = ""  # STOP blocks: "M0", "M2", "M30"; EVENT blocks: "M6", "M5", "M7", "M8", "M9", "M1"

    @property
    def line(self) -> int:
        return self.loc.line
