"""Machine models: a TOML machine file -> a validated, frozen :class:`MachineModel`.

A machine file describes one machine with its controller, in internal units
(mm, s, mm/s, mm/s², mm/s³)::

    name = "kx10"
    description = "..."
    start_mm = [0.0, 0.0, 0.0]      # optional

    [controller]                    # -> ControllerParams
    ipo_cycle_s = 0.002
    ...
    [axes.x]                        # -> AxisLimits   (also [axes.y], [axes.z])
    max_velocity_mm_s = 500.0
    ...
    [drives.x]                      # -> DriveParams  (also [drives.y], [drives.z])
    kv_1_s = 30.0
    ...

Loading is strict, in the style of Klipper's ``ConfigWrapper``: each value is
read through a :class:`Table` by type and bounds, keys that were never read are
rejected with a "did you mean" suggestion, and cross-field rules live in the
dataclasses' ``__post_init__``.  Every problem raises
:class:`~controller.errors.MachineConfigError` naming the file, the table, the
key, the value and what is allowed, e.g.::

    kx10.toml: [controller] lookahead_blocks = 0: must be between 1 and 10000

``--set`` overrides (``"axes.x.max_accel_mm_s2=2500"``) are applied to the
parsed TOML before validation, so they are checked exactly like file values.
"""

from __future__ import annotations

import builtins
import copy
import dataclasses
import math
import os
import re
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from controller.errors import MachineConfigError
from controller.units import S_PER_MIN
from machine_models.table import Table, did_you_mean, dump_toml


AXIS_NAMES = ("x", "y", "z")
MM_PER_M = 1000.0
#: 1 (m/min)/mm, the unit of MD32200 POSCTRL_GAIN, in 1/s (= 16.667 1/s).
KV_1_S_PER_M_MIN_MM = MM_PER_M / S_PER_MIN

#: Largest allowed Kv·T_ipo: the IPO cycle must be short against the position-loop
#: time constant 1/Kv (see MachineModel.__post_init__).
MAX_KV_TIMES_IPO_CYCLE = 0.5
#: Largest allowed Kv·T_v, i.e. damping ζ = 1/(2·sqrt(Kv·T_v)) ≥ 0.5 (step overshoot ≤ 16 %).
MAX_KV_TIMES_VELOCITY_LAG = 1.0
#: Smallest moving CSPLINE window: a cubic needs four points.
MIN_CSPLINE_WINDOW = 4

_PACKAGE = "machine_models"
_MISSING: Any = dataclasses.MISSING


def kv_from_m_min_per_mm(kv_m_min_mm: float) -> float:
    """Position-loop gain from Siemens units to internal units.

    Parameters
    ----------
    kv_m_min_mm : float
        Kv as in MD32200 POSCTRL_GAIN, in (m/min)/mm (velocity per following error).

    Returns
    -------
    float
        Kv in 1/s (1 (m/min)/mm = 16.667 1/s).
    """
    return kv_m_min_mm * KV_1_S_PER_M_MIN_MM


def kv_to_m_min_per_mm(kv_1_s: float) -> float:
    """Position-loop gain from 1/s to (m/min)/mm (inverse of :func:`kv_from_m_min_per_mm`)."""
    return kv_1_s / KV_1_S_PER_M_MIN_MM


def _field(unit: str, doc: str, default: Any = _MISSING) -> Any:
    """A dataclass field with its unit and one-line meaning (shown by ``vcnc machine show``)."""
    return field(default=default, metadata={"unit": unit, "doc": doc})


def field_info(cls: type) -> dict[str, tuple[str, str]]:
    """``{field name: (unit, one-line meaning)}`` of a machine-model dataclass, in field order."""
    return {
        f.name: (f.metadata.get("unit", ""), f.metadata.get("doc", ""))
        for f in dataclasses.fields(cls)
    }


def _default(cls: type, name: str) -> Any:
    """Default value of field ``name`` of dataclass ``cls`` (single source of the defaults)."""
    return next(f.default for f in dataclasses.fields(cls) if f.name == name)


# --------------------------------------------------------------------------------------
# The model
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """Channel-wide controller settings (Sinumerik machine-data analogues in brackets).

    ``accel_split`` says how the axis limits are shared between the two parts of the axis
    acceleration along a path, aᵢ = s̈·Tᵢ + v²·Kᵢ (and of the jerk,
    jᵢ = s⃛·Tᵢ + 3·v·s̈·Kᵢ + v³·Qᵢ):

    * ``"exact"`` (default): no fixed shares; the planner keeps every axis within
      a_max_i and j_max_i exactly (``controller.planner``), straight elements get the
      whole axis limits.
    * ``"md20602"``: the controller's fixed rule on curved elements (arcs, splines,
      blends; straight lines and rapids keep the full limits).  With
      c = ``curv_effect_on_path_accel`` (like MD20602 CURV_EFFECT_ON_PATH_ACCEL),
      ``c·a_max_i`` is reserved for the centripetal part (|v²·Kᵢ| ≤ c·a_max_i) and
      ``(1 − c)·a_max_i`` is left for the path acceleration; ``curv_effect_on_path_jerk``
      (MD20603 CURV_EFFECT_ON_PATH_JERK) does the same for the jerk.  c = 0 means *no
      reservation*: each part may use the full axis limit on its own, so their sum may
      exceed it, as on a Sinumerik with MD20602 = 0 (reported as an exemption).

    ``rounding_tolerance_mm`` is the contour tolerance ε of corner rounding (G642/G645
    without ``CTOL=``, G641 without ``ADIS=``): the blend of :mod:`controller.path.blend`
    passes within ε of a line–line corner (Siemens: 0.01 mm suits most applications).
    """

    ipo_cycle_s: float = _field("s", "interpolation (IPO) cycle: one set-point per cycle")
    lookahead_blocks: int = _field(
        "blocks", "prepared-block buffer; v = 0 assumed at its end (MD28060 MM_IPO_BUFFER_SIZE)"
    )
    max_path_jerk_mm_s3: float = _field("mm/s³", "jerk limit along the path in SOFT (MD20600)")
    compress_pos_tol_mm: float = _field(
        "mm", "axis tolerance of compressors COMPON/COMPCURV/COMPCAD without CTOL= (MD33100 COMPRESS_POS_TOL)"
    )
    chord_tolerance_mm: float = _field(
        "mm", "max chord error of IPO sampling: v²·T²·κ/8 ≤ tol"
    )
    rapid_feed_mm_s: float = _field("mm/s", "path rate of G0 (≤ every axis' max velocity)")
    arc_radius_tolerance_mm: float = _field(
        "mm", "allowed start/end radius mismatch of G2/G3 (like MD21000)"
    )
    curv_effect_on_path_accel: float = _field(
        "", "accel_split = md20602 only: share c of axis accel reserved for the centripetal "
        "part on curved elements; 0 = no reservation (MD20602)", 0.0
    )
    curv_effect_on_path_jerk: float = _field(
        "", "accel_split = md20602 only: share of axis jerk reserved for the curvature terms "
        "on curved elements; 0 = no reservation (MD20603)", 0.0
    )
    accel_split: str = _field(
        "", "how the axis limits are shared along curves: exact (every axis within its limits, "
        "solved by the planner) | md20602 (fixed shares on curved elements)", "exact"
    )
    max_accel_ovl_factor: float = _field(
        "", "axis velocity jump allowed at a knee = factor·a_max·ipo_cycle (MD32310)", 1.2
    )
    bspline_knots: str = _field(
        "", "BSPLINE knot spacing without PL=: uniform | chord | centripetal", "chord"
    )
    cspline_window: int = _field(
        "points", "CSPLINE moving window (MD20160 CUBIC_SPLINE_BLOCKS); 0 = global solve", 8
    )
    feed_override: float = _field("", "feed override factor (0 < f ≤ 1.2)", 1.0)
    rounding_tolerance_mm: float = _field(
        "mm", "G642/G645 corner tolerance without CTOL= (also G641 without ADIS=); "
        "like MD33120 PATH_TRANS_POS_TOL", 0.01
    )
    rapid_mode: str = _field(
        "", "G0: interpolated (one straight line, min over axes of rapid_i/|T_i|) | dog_leg "
        "(each axis at its own rate)", "interpolated"
    )

    def __post_init__(self) -> None:
        if 0 < self.cspline_window < MIN_CSPLINE_WINDOW:
            raise MachineConfigError(
                f"cspline_window = {self.cspline_window}: must be 0 (global solve) or at least "
                f"{MIN_CSPLINE_WINDOW} (points of a moving cubic window)"
            )


@dataclass(frozen=True, slots=True)
class AxisLimits:
    """Kinematic limits of one linear axis (MD32000 / MD32300 / MD32431 and soft limits).

    Position limits are in machine coordinates, the frame the path is built in (program
    coordinates plus the active work offset, :class:`Setup`; with the default zero offsets
    they are the program coordinates).
    """

    max_velocity_mm_s: float = _field("mm/s", "max axis velocity (MD32000 MAX_AX_VELO)")
    max_accel_mm_s2: float = _field("mm/s²", "max axis acceleration (MD32300 MAX_AX_ACCEL)")
    max_jerk_mm_s3: float = _field("mm/s³", "max axis jerk (MD32431 MAX_AX_JERK)")
    min_mm: float = _field("mm", "lower software limit")
    max_mm: float = _field("mm", "upper software limit")
    transition_jerk_mm_s3: float | None = _field(
        "mm/s³",
        "axis jerk allowed at curvature jumps, e.g. line -> arc (MD32432 PATH_TRANS_JERK_LIM): "
        "the speed there is capped to v²·|ΔK| <= J·T_ipo; absent = no cap, not judged",
        None,
    )
    rapid_mm_s: float | None = _field(
        "mm/s", "G0 rate of this axis (MD32000 in G0); absent = [controller] rapid_feed_mm_s", None
    )

    def __post_init__(self) -> None:
        if self.rapid_mm_s is not None and not 0.0 < self.rapid_mm_s <= self.max_velocity_mm_s:
            raise MachineConfigError(
                f"rapid_mm_s = {self.rapid_mm_s!r}: must be positive and at most max_velocity_mm_s "
                f"= {self.max_velocity_mm_s!r}"
            )
        if not self.min_mm < self.max_mm:
            raise MachineConfigError(
                f"min_mm = {self.min_mm!r}, max_mm = {self.max_mm!r}: min_mm must be below max_mm"
            )


@dataclass(frozen=True, slots=True)
class DriveParams:
    """Position loop and closed speed loop of one axis drive (see ``controller.drives.transfer``).

    Model: the velocity command is u = Kv·(x_in − x) + k_ffw·ẋ_cmd, and the closed speed
    loop is a first-order lag of time constant T_v: T_v·ẍ + ẋ = u.  While feedforward is
    off, x_in = x_cmd and the feedforward term is absent; while it is on, the position
    controller compares the set-point delayed by a model of the closed speed loop,
    x_in = x_cmd/(1 + T_eq·s) with T_eq = ``equivalent_speed_loop_time_s`` (like MD32810
    EQUIV_SPEEDCTRL_TIME), so that it does not fight the lag of the feedforward path.
    With k_ffw = 1 and T_eq = T_v the axis follows X/X_cmd = 1/(1 + T_v·s); T_eq = 0 turns
    the symmetrisation off.  Position transfer function without feedforward
    Kv / (T_v·s² + s + Kv): damping ζ = 1/(2·sqrt(Kv·T_v)), no overshoot for Kv·T_v ≤ 1/4.

    ``equivalent_speed_loop_time_s`` left at ``None`` is set to
    ``velocity_loop_time_constant_s`` (perfectly matched); it is always a float after
    construction.
    """

    kv_1_s: float = _field(
        "1/s", "position-loop gain Kv (MD32200, in (m/min)/mm = 16.667 1/s)"
    )
    feedforward: bool = _field("", "speed feedforward on until FFWON/FFWOF (MD32630)")
    velocity_loop_time_constant_s: float = _field(
        "s", "closed speed-loop time constant T_v of the drive (modelled by MD32810)"
    )
    feedforward_gain: float = _field("", "feedforward weight k_ffw (MD32610)", 1.0)
    equivalent_speed_loop_time_s: float | None = _field(
        "s",
        "set-point delay T_eq under feedforward (MD32810 EQUIV_SPEEDCTRL_TIME); "
        "default = T_v (matched), 0 = none",
        None,
    )

    def __post_init__(self) -> None:
        if self.equivalent_speed_loop_time_s is None:  # frozen: set the matched default
            object.__setattr__(
                self, "equivalent_speed_loop_time_s", self.velocity_loop_time_constant_s
            )
        if not 0.0 <= self.equivalent_speed_loop_time_s < math.inf:
            raise MachineConfigError(
                f"equivalent_speed_loop_time_s = {self.equivalent_speed_loop_time_s!r}: "
                "must be a finite number, at least 0"
            )
        product = self.kv_1_s * self.velocity_loop_time_constant_s
        if product > MAX_KV_TIMES_VELOCITY_LAG:
            raise MachineConfigError(
                f"kv_1_s = {self.kv_1_s!r}, velocity_loop_time_constant_s = "
                f"{self.velocity_loop_time_constant_s!r}: kv_1_s·velocity_loop_time_constant_s "
                f"= {product:.3g} must be at most {MAX_KV_TIMES_VELOCITY_LAG:g} (damping "
                "1/(2·sqrt(Kv·T_v)) below 0.5: the axis would overshoot a step by more than 16 %)"
            )

    @property
    def kv_m_min_mm(self) -> float:
        """Kv in (m/min)/mm, the unit of MD32200 POSCTRL_GAIN."""
        return kv_to_m_min_per_mm(self.kv_1_s)

    @property
    def damping(self) -> float:
        """Damping ratio ζ = 1/(2·sqrt(Kv·T_v)) without feedforward (inf if T_v = 0)."""
        product = self.kv_1_s * self.velocity_loop_time_constant_s
        return math.inf if product == 0.0 else 0.5 / math.sqrt(product)


@dataclass(frozen=True, slots=True)
class AxesLimits:
    """Limits of the three linear axes; iterate for (x, y, z)."""

    x: AxisLimits
    y: AxisLimits
    z: AxisLimits

    def __iter__(self) -> Iterator[AxisLimits]:
        return iter((self.x, self.y, self.z))

    def as_arrays(self) -> dict[str, np.ndarray]:
        """Per-axis limits as read-only arrays, shape (3,), order (x, y, z).

        Returns
        -------
        dict[str, np.ndarray]
            Keys ``max_velocity_mm_s``, ``max_accel_mm_s2``, ``max_jerk_mm_s3``,
            ``min_mm``, ``max_mm``.
        """
        arrays = {}
        for f in dataclasses.fields(AxisLimits):
            arr = np.array([getattr(axis, f.name) for axis in self], dtype=float)
            arr.setflags(write=False)
            arrays[f.name] = arr
        return arrays


@dataclass(frozen=True, slots=True)
class Drives:
    """Drive parameters of the three linear axes; iterate for (x, y, z)."""

    x: DriveParams
    y: DriveParams
    z: DriveParams

    def __iter__(self) -> Iterator[DriveParams]:
        return iter((self.x, self.y, self.z))


#: Spindle waits (``cycle.spindle_wait``): which move waits for the spindle to reach its speed.
SPINDLE_WAITS = ("feed", "next_move")
#: Rapid modes (``controller.rapid_mode``): how a G0 moves the axes.
RAPID_MODES = ("interpolated", "dog_leg")
#: Work offset names of the setup table, in order (G10 L2 P1 … P6 sets G54 … G59).
WORK_OFFSET_NAMES = ("G54", "G55", "G56", "G57", "G58", "G59")


@dataclass(frozen=True, slots=True)
class CycleTimes:
    """The non-cutting times of the machine cycle (TOML table ``[cycle]``), s and rpm/s.

    Each becomes a hold of the set-point at its place in the program (like a G4 dwell), with
    its category in ``cycle_time_by_category_s``.  A time of 0 (every default) is no hold at
    all: the path does not even stop there, so a model without ``[cycle]`` moves exactly as
    before these keys existed.

    The first feed move (G1/G2/G3/spline, not G0) after ``M3``/``M4`` or an ``S`` change waits
    |ΔS| / ``spindle_accel_rpm_s`` + ``spindle_settle_s`` for the spindle to reach the speed
    (the controller's "spindle speed reached" signal), ΔS from the speed the spindle last
    reached; with ``spindle_wait = "next_move"`` the first move of any kind after the block
    that changed the speed waits instead (that block itself moves at once).  The time the
    spindle already ran during the moves before the wait is not subtracted.
    """

    tool_change_s: float = _field("s", "M6 (also T… M6 on one line; T alone only preselects)", 0.0)
    spindle_accel_rpm_s: float | None = _field(
        "rpm/s", "spindle run-up rate: the first feed move after M3/M4/S waits |ΔS|/this; "
        "absent = no wait", None
    )
    spindle_settle_s: float = _field(
        "s", "added to every spindle wait: the controller's delay after the speed is reached", 0.0
    )
    spindle_wait: str = _field(
        "", "which move waits for the spindle: \"feed\" (the first G1/G2/G3 after M3/M4/S) or "
        "\"next_move\" (the first move, G0 too, after the block that changed the speed)", "feed"
    )
    spindle_stop_s: float = _field("s", "M5: the spindle stops (time to standstill)", 0.0)
    program_stop_s: float = _field("s", "M0: the operator's restart after the programmed stop", 0.0)
    optional_stop: bool = _field(
        "", "M1 stops (the operator panel's optional-stop switch; vcnc simulate --optional-stop)", False
    )
    coolant_s: float = _field("s", "M7/M8 (coolant on) and M9 (off)", 0.0)
    program_start_s: float = _field("s", "before the first block (cycle start to first motion)", 0.0)
    program_end_s: float = _field("s", "after the last block (M2/M30: reset, rewind, part count)", 0.0)
    tapping_reversal_s: float = _field(
        "s", "G84/G74: spindle reversal at the hole bottom (stop and restart the other way)", 0.0
    )


@dataclass(frozen=True, slots=True)
class CompressorParams:
    """The compressor COMPON/COMPCURV/COMPCAD (TOML table ``[compressor]``; its tolerance is
    ``controller.compress_pos_tol_mm``, MD33100).  See :mod:`controller.path.compressor`."""

    corner_angle_deg: float = _field(
        "deg", "a turn above this between two G1 blocks is a corner the compressor keeps "
        "(SD42470 CRIT_SPLINE_ANGLE)", 36.0
    )
    max_block_length_mm: float = _field(
        "mm", "G1 blocks longer than this are not compressed (like MD20170 "
        "COMPRESS_BLOCK_PATH_LIMIT)", 20.0
    )


def _read_compressor(t: Table) -> CompressorParams:
    c = CompressorParams
    values = dict(
        corner_angle_deg=t.float("corner_angle_deg", _default(c, "corner_angle_deg"), above=0.0, below=90.0),
        max_block_length_mm=t.float("max_block_length_mm", _default(c, "max_block_length_mm"), above=0.0),
    )
    t.finish()
    return t.construct(CompressorParams, **values)


@dataclass(frozen=True, slots=True)
class Setup:
    """Where the part is on the machine: work offsets and reference positions, machine
    coordinates in mm (TOML: the table ``[work_offsets]`` and the top-level ``home_mm`` and
    ``g30_mm``).

    The path is built in machine coordinates: a programmed absolute position plus the active
    work offset (G54 … G59, Sinumerik G54 … G57; a missing offset is zero, the default).
    ``G28``/``G30`` move to ``home_mm``/``g30_mm`` via their intermediate point, ``G53``/``SUPA``
    take the block's values as machine coordinates.
    """

    work_offsets: tuple[tuple[str, tuple[float, float, float]], ...] = _field(
        "mm", "work offsets by name (G54 … G59), machine coordinates of the program zero", ()
    )
    home_mm: tuple[float, float, float] = _field("mm", "G28 reference position (machine coordinates)",
                                                 (0.0, 0.0, 0.0))
    g30_mm: tuple[float, float, float] = _field("mm", "G30 second reference position (machine coordinates)",
                                                (0.0, 0.0, 0.0))

    def offset_mm(self, name: str) -> tuple[float, float, float]:
        """The work offset ``name`` ("G54" …), zero when the table does not set it."""
        return dict(self.work_offsets).get(name, (0.0, 0.0, 0.0))


@dataclass(frozen=True, slots=True)
class MachineModel:
    """One machine: controller settings, axis limits and drives, in internal units.

    Built by :func:`load_machine`; immutable.  ``source`` is the file the model was read
    from.  Cross-field rules checked here:

    - ``rapid_feed_mm_s`` ≤ every axis' ``max_velocity_mm_s`` (G0 may run along any axis);
    - ``ipo_cycle_s·kv_1_s ≤ 0.5`` for every drive: set-points are linearly interpolated
      between IPO cycles, and a cycle must stay short against the position-loop time
      constant 1/Kv for the set-point stream to describe the motion the loop follows;
    - ``start_mm`` lies within the software limits.
    """

    name: str
    description: str
    source: str
    controller: ControllerParams
    axes: AxesLimits
    drives: Drives
    start_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cycle: CycleTimes = CycleTimes()
    setup: Setup = Setup()
    compressor: CompressorParams = CompressorParams()

    def __post_init__(self) -> None:
        if len(self.start_mm) != len(AXIS_NAMES):
            raise MachineConfigError(f"start_mm = {list(self.start_mm)}: must have 3 values")
        object.__setattr__(self, "start_mm", tuple(builtins.float(v) for v in self.start_mm))
        rapid = self.controller.rapid_feed_mm_s
        for axis_name, axis in zip(AXIS_NAMES, self.axes):
            if rapid > axis.max_velocity_mm_s:
                raise MachineConfigError(
                    f"[controller] rapid_feed_mm_s = {rapid!r}: must be at most every axis' "
                    f"velocity, but [axes.{axis_name}] max_velocity_mm_s = "
                    f"{axis.max_velocity_mm_s!r} (G0 may run along any axis)"
                )
        ipo = self.controller.ipo_cycle_s
        for axis_name, drive in zip(AXIS_NAMES, self.drives):
            if ipo * drive.kv_1_s > MAX_KV_TIMES_IPO_CYCLE:
                raise MachineConfigError(
                    f"[controller] ipo_cycle_s = {ipo!r} is too long for [drives.{axis_name}] "
                    f"kv_1_s = {drive.kv_1_s!r}: ipo_cycle_s·kv_1_s = {ipo * drive.kv_1_s:.3g} "
                    f"must be at most {MAX_KV_TIMES_IPO_CYCLE:g} (position-loop time constant "
                    f"1/Kv = {1.0 / drive.kv_1_s:.4g} s)"
                )
        for i, (axis_name, axis) in enumerate(zip(AXIS_NAMES, self.axes)):
            if not axis.min_mm <= self.start_mm[i] <= axis.max_mm:
                raise MachineConfigError(
                    f"start_mm[{i}] = {self.start_mm[i]!r}: must be within [axes.{axis_name}] "
                    f"min_mm..max_mm = {axis.min_mm!r}..{axis.max_mm!r}"
                )

    @property
    def ipo_cycle_s(self) -> float:
        """Shortcut for ``controller.ipo_cycle_s`` (s)."""
        return self.controller.ipo_cycle_s

    @property
    def axis_rapid_mm_s(self) -> tuple[float, float, float]:
        """G0 rate of each axis (x, y, z), mm/s (``axes.<a>.rapid_mm_s``, default the path rate)."""
        rapid = self.controller.rapid_feed_mm_s
        return tuple(rapid if a.rapid_mm_s is None else a.rapid_mm_s for a in self.axes)

    def rapid_speed_mm_s(self, tangent: np.ndarray) -> np.ndarray:
        """Path speed of a G0 along unit tangents ``tangent`` (N, 3) -> (N,) mm/s.

        Each axis moves at most at its G0 rate: v = min over the axes of rapid_i / |T_i|.  In
        ``"interpolated"`` mode the path rate ``controller.rapid_feed_mm_s`` caps it too (so
        with the per-axis rates at their default, the path rate, every G0 runs at the path
        rate); in ``"dog_leg"`` mode the legs of the G0 (see
        :func:`controller.path.rapids.dog_leg_points`) point along (±rapid_i) of their moving
        axes, where this is each axis' own rate.
        """
        t = np.abs(np.asarray(tangent, dtype=float).reshape(-1, 3))
        rates = np.asarray(self.axis_rapid_mm_s, dtype=float)
        with np.errstate(divide="ignore"):
            v = np.min(np.where(t > 0.0, rates / np.where(t > 0.0, t, 1.0), np.inf), axis=1)
        if self.controller.rapid_mode == "interpolated":
            v = np.minimum(v, self.controller.rapid_feed_mm_s)
        return np.where(np.isfinite(v), v, self.controller.rapid_feed_mm_s)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict with the layout of the TOML file (``source`` is not included)."""
        return {
            "name": self.name,
            "description": self.description,
            "start_mm": list(self.start_mm),
            "controller": _plain(self.controller),
            "axes": {n: _plain(a) for n, a in zip(AXIS_NAMES, self.axes)},
            "drives": {n: _plain(d) for n, d in zip(AXIS_NAMES, self.drives)},
            **self._cycle_and_setup_dict(),
            "compressor": _plain(self.compressor),
        }

    def _cycle_and_setup_dict(self) -> dict[str, Any]:
        """The ``[cycle]`` and ``[work_offsets]`` tables and ``home_mm``/``g30_mm`` (only what the
        file needs: tables at their defaults are left out, so older files round-trip unchanged)."""
        out: dict[str, Any] = {}
        if self.cycle != CycleTimes():
            out["cycle"] = _plain(self.cycle)
        if self.setup.work_offsets:
            out["work_offsets"] = {name: list(v) for name, v in self.setup.work_offsets}
        if self.setup.home_mm != Setup().home_mm:
            out["home_mm"] = list(self.setup.home_mm)
        if self.setup.g30_mm != Setup().g30_mm:
            out["g30_mm"] = list(self.setup.g30_mm)
        return out

    def to_toml(self) -> str:
        """The model as TOML text that :func:`load_machine` reads back to an equal model."""
        return dump_toml(self.to_dict())

    def with_overrides(self, overrides: Sequence[str]) -> MachineModel:
        """A copy with ``KEY=VALUE`` overrides applied, validated like file values.

        Parameters
        ----------
        overrides : sequence of str
            E.g. ``["controller.lookahead_blocks=10", "drives.y.feedforward=false"]``.

        Raises
        ------
        MachineConfigError
            Malformed override, unknown key (with a suggestion), bad type or range.
        """
        return _build(self.to_dict(), self.source, _display_name(self.source), overrides)


def _plain(obj: Any) -> dict[str, Any]:
    """A flat dataclass as a dict of plain values (tuples become lists; an optional key left at
    ``None`` is omitted: TOML has no null, and an absent key reads back as ``None``)."""
    out = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None:
            continue
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out



# --------------------------------------------------------------------------------------
# Reading the sections
# --------------------------------------------------------------------------------------


def _read_controller(t: Table) -> ControllerParams:
    c = ControllerParams
    values = dict(
        ipo_cycle_s=t.float("ipo_cycle_s", minval=1e-4, maxval=0.05),
        lookahead_blocks=t.int("lookahead_blocks", minval=1, maxval=10000),
        max_path_jerk_mm_s3=t.float("max_path_jerk_mm_s3", above=0.0),
        curv_effect_on_path_accel=t.float(
            "curv_effect_on_path_accel", _default(c, "curv_effect_on_path_accel"),
            minval=0.0, below=1.0,
        ),
        max_accel_ovl_factor=t.float(
            "max_accel_ovl_factor", _default(c, "max_accel_ovl_factor"), minval=0.0
        ),
        curv_effect_on_path_jerk=t.float(
            "curv_effect_on_path_jerk", _default(c, "curv_effect_on_path_jerk"),
            minval=0.0, below=1.0,
        ),
        accel_split=t.choice("accel_split", ("exact", "md20602"), _default(c, "accel_split")),
        compress_pos_tol_mm=t.float("compress_pos_tol_mm", above=0.0),
        chord_tolerance_mm=t.float("chord_tolerance_mm", above=0.0),
        bspline_knots=t.choice(
            "bspline_knots", ("uniform", "chord", "centripetal"), _default(c, "bspline_knots")
        ),
        cspline_window=t.int(
            "cspline_window", _default(c, "cspline_window"), minval=0, maxval=10000
        ),
        rapid_feed_mm_s=t.float("rapid_feed_mm_s", above=0.0),
        feed_override=t.float("feed_override", _default(c, "feed_override"), above=0.0, maxval=1.2),
        arc_radius_tolerance_mm=t.float("arc_radius_tolerance_mm", above=0.0),
        rounding_tolerance_mm=t.float(
            "rounding_tolerance_mm", _default(c, "rounding_tolerance_mm"), above=0.0
        ),
        rapid_mode=t.choice("rapid_mode", RAPID_MODES, _default(c, "rapid_mode")),
    )
    t.finish()
    return t.construct(ControllerParams, **values)


def _read_axis(t: Table) -> AxisLimits:
    values = dict(
        max_velocity_mm_s=t.float("max_velocity_mm_s", above=0.0),
        max_accel_mm_s2=t.float("max_accel_mm_s2", above=0.0),
        max_jerk_mm_s3=t.float("max_jerk_mm_s3", above=0.0),
        min_mm=t.float("min_mm"),
        max_mm=t.float("max_mm"),
        transition_jerk_mm_s3=t.float("transition_jerk_mm_s3", None, above=0.0),
        rapid_mm_s=t.float("rapid_mm_s", None, above=0.0),
    )
    t.finish()
    return t.construct(AxisLimits, **values)


def _read_drive(t: Table) -> DriveParams:
    values = dict(
        kv_1_s=t.float("kv_1_s", above=0.0, maxval=1000.0),
        feedforward=t.bool("feedforward"),
        feedforward_gain=t.float(
            "feedforward_gain", _default(DriveParams, "feedforward_gain"), minval=0.0, maxval=1.0
        ),
        velocity_loop_time_constant_s=t.float(
            "velocity_loop_time_constant_s", minval=0.0, maxval=0.1
        ),
        # Absent: None, which DriveParams matches to the speed loop (T_eq = T_v).
        equivalent_speed_loop_time_s=t.float(
            "equivalent_speed_loop_time_s", None, minval=0.0, maxval=0.1
        ),
    )
    t.finish()
    return t.construct(DriveParams, **values)


def _read_per_axis(t: Table, reader: Any) -> dict[str, Any]:
    per_axis = {name: reader(t.table(name)) for name in AXIS_NAMES}
    t.finish()
    return per_axis


def _read_machine(t: Table, source: str) -> MachineModel:
    name = t.str("name")
    description = t.str("description", "")
    start_mm = t.floats("start_mm", 3, _default(MachineModel, "start_mm"))
    controller = _read_controller(t.table("controller"))
    axes = AxesLimits(**_read_per_axis(t.table("axes"), _read_axis))
    drives = Drives(**_read_per_axis(t.table("drives"), _read_drive))
    cycle = _read_cycle(t.optional_table("cycle"))
    setup = _read_setup(t)
    compressor = _read_compressor(t.optional_table("compressor"))
    t.finish()
    return t.construct(
        MachineModel,
        name=name,
        description=description,
        source=source,
        controller=controller,
        axes=axes,
        drives=drives,
        start_mm=start_mm,
        cycle=cycle,
        setup=setup,
        compressor=compressor,
    )


def _read_cycle(t: Table) -> CycleTimes:
    c = CycleTimes
    seconds = {name: t.float(name, _default(c, name), minval=0.0, maxval=3600.0)
               for name in ("tool_change_s", "spindle_settle_s", "spindle_stop_s", "program_stop_s", "coolant_s",
                            "program_start_s", "program_end_s", "tapping_reversal_s")}
    values = dict(
        spindle_accel_rpm_s=t.float("spindle_accel_rpm_s", None, above=0.0),
        optional_stop=t.bool("optional_stop", _default(c, "optional_stop")),
        spindle_wait=t.choice("spindle_wait", SPINDLE_WAITS, _default(c, "spindle_wait")),
        **seconds,
    )
    t.finish()
    return t.construct(CycleTimes, **values)


def _read_setup(t: Table) -> Setup:
    """``[work_offsets]`` (G54 … G59 = [x, y, z], each optional) and ``home_mm``/``g30_mm``."""
    offsets = t.optional_table("work_offsets")
    for key in offsets.keys():
        if key not in WORK_OFFSET_NAMES:
            raise offsets.error(key, f"unknown work offset{did_you_mean(key, WORK_OFFSET_NAMES)} "
                                f"(known: {', '.join(WORK_OFFSET_NAMES)})")
    work = tuple((name, offsets.floats(name, 3)) for name in WORK_OFFSET_NAMES if name in offsets.keys())
    offsets.finish()
    s = Setup
    return Setup(work_offsets=work, home_mm=t.floats("home_mm", 3, _default(s, "home_mm")),
                 g30_mm=t.floats("g30_mm", 3, _default(s, "g30_mm")))


# --------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------

_KEY_RE = re.compile(r"^[A-Za-z0-9_-]+(\.[A-Za-z0-9_-]+)*$")


def parse_override(text: str) -> tuple[str, Any]:
    """Split one ``KEY=VALUE`` override into a dotted key and a TOML value.

    The value is read as a TOML value (``10``, ``2.5e3``, ``false``, ``[0, 0, 5]``,
    ``"chord"``); anything that is not valid TOML is taken as a bare string, so
    ``controller.bspline_knots=chord`` works without quotes.

    Parameters
    ----------
    text : str
        E.g. ``"axes.x.max_accel_mm_s2=2500"``.

    Returns
    -------
    tuple[str, Any]
        ``("axes.x.max_accel_mm_s2", 2500)``.

    Raises
    ------
    MachineConfigError
        No ``=``, or an empty or malformed key.
    """
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        raise MachineConfigError(
            f"--set {text!r}: expected KEY=VALUE, e.g. controller.lookahead_blocks=10"
        )
    if not _KEY_RE.match(key):
        raise MachineConfigError(
            f"--set {text!r}: bad key {key!r}: expected dotted names like axes.x.max_accel_mm_s2"
        )
    try:
        doc = tomllib.loads(f"v = {raw}")
    except tomllib.TOMLDecodeError:
        return key, raw
    return (key, doc["v"]) if set(doc) == {"v"} else (key, raw)


def _apply_overrides(
    data: Mapping[str, Any], overrides: Sequence[str], display: str
) -> tuple[dict[str, Any], dict[str, str]]:
    """A deep copy of ``data`` with the overrides set; also returns dotted key -> override text."""
    if isinstance(overrides, str):
        raise TypeError("overrides must be a sequence of 'KEY=VALUE' strings, not one string")
    result = copy.deepcopy(dict(data))
    origins: dict[str, str] = {}
    for text in overrides:
        try:
            key, value = parse_override(text)
        except MachineConfigError as exc:
            raise MachineConfigError(f"{display}: {exc}") from None
        *tables, leaf = key.split(".")
        node = result
        for depth, part in enumerate(tables, start=1):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                prefix = ".".join(tables[:depth])
                raise MachineConfigError(
                    f"{display}: --set {text}: {prefix} is a value, not a table"
                )
            node = child
        node[leaf] = value
        origins[key] = text.strip()
    return result, origins


# --------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------


def list_machines() -> tuple[str, ...]:
    """Names of the machine models shipped with vcnc (``machine_models/*.toml``)."""
    root = resources.files(_PACKAGE)
    names = (p.name.removesuffix(".toml") for p in root.iterdir() if p.name.endswith(".toml"))
    return tuple(sorted(names))


def _package_dir() -> Path:
    return Path(str(resources.files(_PACKAGE)))


def _display_name(source: str) -> str:
    """How a file is named in messages: shipped models by file name, user files as given."""
    path = Path(source)
    return path.name if path.parent == _package_dir() else source


def _looks_like_path(text: str) -> bool:
    separators = [s for s in (os.sep, os.altsep, "/") if s]
    return text.endswith(".toml") or any(s in text for s in separators)


def _locate(name_or_path: str | Path) -> tuple[Path, str]:
    """The file to read and its display name, for a machine name or a path."""
    if isinstance(name_or_path, Path) or _looks_like_path(name_or_path):
        return Path(name_or_path), str(name_or_path)
    name = name_or_path.strip()
    known = list_machines()
    if name not in known:
        hint = did_you_mean(name, known)
        raise MachineConfigError(
            f"unknown machine {name!r}{hint}; shipped machines: {', '.join(known) or 'none'} "
            "(or give the path of a .toml file)"
        )
    return _package_dir() / f"{name}.toml", f"{name}.toml"


def _parse_toml(path: Path, display: str) -> dict[str, Any]:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise MachineConfigError(f"{display}: no such machine file") from None
    except IsADirectoryError:
        raise MachineConfigError(f"{display}: is a directory, not a machine file") from None
    except OSError as exc:
        raise MachineConfigError(f"{display}: cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MachineConfigError(f"{display}: not UTF-8 text (byte {exc.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MachineConfigError(_toml_error_message(display, text, str(exc))) from None


def _toml_error_message(display: str, text: str, message: str) -> str:
    """black-style ``file:line:col: invalid TOML: ...`` with the line and a caret."""
    match = re.search(r"\s*\(at line (\d+), column (\d+)\)$", message)
    if match is None:
        return f"{display}: invalid TOML: {message}"
    line_no, column = int(match.group(1)), int(match.group(2))
    detail = message[: match.start()]
    lines = text.splitlines()
    head = f"{display}:{line_no}:{column}: invalid TOML: {detail}"
    if not 1 <= line_no <= len(lines):
        return head
    return f"{head}\n    {lines[line_no - 1]}\n    {' ' * (column - 1)}^"


def _build(
    data: Mapping[str, Any], source: str, display: str, overrides: Sequence[str]
) -> MachineModel:
    merged, origins = _apply_overrides(data, overrides, display)
    return _read_machine(Table(merged, display, "", origins), source)


def load_machine(name_or_path: str | Path, overrides: Sequence[str] = ()) -> MachineModel:
    """Load and validate a machine model.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped model name (``"kx10"`` -> ``machine_models/kx10.toml``) or the path of
        a TOML file (anything with a path separator or ending in ``.toml``).
    overrides : sequence of str, optional
        ``KEY=VALUE`` strings with dotted keys (``"controller.lookahead_blocks=10"``,
        ``"axes.x.max_accel_mm_s2=2500"``, ``"drives.y.feedforward=false"``), applied to
        the file before validation.

    Returns
    -------
    MachineModel

    Raises
    ------
    MachineConfigError
        Unknown machine, unreadable file, TOML syntax error (with line and column),
        missing, unknown or mistyped key, value out of range, failed cross-field check.
    """
    path, display = _locate(name_or_path)
    data = _parse_toml(path, display)
    return _build(data, str(path), display, overrides)


def machine_from_dict(
    data: Mapping[str, Any], source: str = "<dict>", overrides: Sequence[str] = ()
) -> MachineModel:
    """Validate an already parsed machine description (same layout and rules as the file).

    Parameters
    ----------
    data : Mapping
        Layout of the TOML file, e.g. the output of :meth:`MachineModel.to_dict`.
    source : str
        Name used in messages and stored as ``MachineModel.source``.
    overrides : sequence of str, optional
        As for :func:`load_machine`.
    """
    return _build(data, source, source, overrides)
