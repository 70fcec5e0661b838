"""Planner types: the array input (PathSamples, PlannerLimits) and output (VelocityLimit, FeedPlan).

The planner is path-agnostic: it sees the path only through samples on a fine arc-length grid
(``PathSamples``), which the path stage fills from its vectorised ``evaluate(s)``.  All arrays
are converted to float/int numpy arrays at construction and made read-only.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from controller.errors import MachineConfigError
from controller.perf import searchsorted_sorted

N_AXES = 3


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _as_array(obj, name: str, value, dtype, shape: tuple) -> np.ndarray:
    """Convert ``value`` to a read-only array and check its shape (-1 = any length)."""
    array = np.array(value, dtype=dtype, copy=True)
    if array.size == 0 and len(shape) == 2:
        array = array.reshape(0, shape[1])
    if array.ndim != len(shape) or any(want not in (-1, got) for want, got in zip(shape, array.shape)):
        raise ValueError(f"PathSamples.{name}: expected shape {shape}, got {array.shape}")
    object.__setattr__(obj, name, _frozen(array))
    return array


@dataclass(frozen=True, slots=True, eq=False)
class PathSamples:
    """The path as the planner sees it: samples on an increasing arc-length grid.

    Attributes
    ----------
    s_mm : ndarray, shape (N,)
        Strictly increasing arc length, from 0 to the path length L, fine (0.05-0.5 mm) and
        including every block boundary, knee and stop.
    tangent : ndarray, shape (N, 3)
        T = dr/ds (unit vector, dimensionless).
    curvature : ndarray, shape (N, 3)
        K = d²r/ds² in 1/mm.
    dcurvature : ndarray, shape (N, 3)
        Q = d³r/ds³ in 1/mm².
    feed_mm_s : ndarray, shape (N,)
        Programmed feed × override (rapid blocks carry the rapid rate), mm/s.
    line : ndarray of int, shape (N,)
        NC line of the block each sample belongs to (for messages and reports).
    block : ndarray of int, shape (N,)
        Block index of each sample.
    block_end_s_mm : ndarray, shape (B,)
        s at the end of each programmed motion block (increasing, last = L); the look-ahead
        buffer counts blocks with it.
    stop_s_mm : ndarray, shape (M,)
        s where the speed must be zero (G9/G60, dwell, M0, ...); 0 and L are implied.
    knee_s_mm : ndarray, shape (J,)
        s of non-tangent joints in continuous-path mode (corners).
    knee_dir_in, knee_dir_out : ndarray, shape (J, 3)
        Unit tangent before and after each knee.
    knee_line : ndarray of int, shape (J,)
        NC line of the block that starts at each knee.
    knee_dk : ndarray, shape (J, 3), optional
        The jump of the curvature vector at each knee, K_out − K_in, 1/mm (default: none, e.g.
        between two lines); an arc meeting a line at a corner steps the centripetal
        acceleration v²·K_i there as well as the velocity (``velocity_limit.apply_knee_caps``).
    jump_s_mm : ndarray, shape (H,)
        s of tangent joints where the curvature jumps (line → arc, arc → arc of another radius).
    jump_dk : ndarray, shape (H, 3)
        The jump of the curvature vector there, K_out − K_in, 1/mm.
    arc_id : ndarray of int, shape (N,), optional
        Index of the arc element (G2/G3) each sample belongs to, -1 elsewhere (default: no
        arcs).  An arc runs at one speed (``velocity_limit``).
    position_mm : ndarray, shape (N, 3), optional
        r(s); used by the toppra reference and the interpolator when no position function is
        given.  If omitted, it is integrated from the tangent (starting at the origin).
    block_end_index, stop_index, knee_index, jump_index : ndarray of int
        Sample index of each block end, stop, knee and curvature jump (derived, not passed).
    """

    s_mm: np.ndarray
    tangent: np.ndarray
    curvature: np.ndarray
    dcurvature: np.ndarray
    feed_mm_s: np.ndarray
    line: np.ndarray
    block: np.ndarray
    block_end_s_mm: np.ndarray
    stop_s_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    knee_s_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    knee_dir_in: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    knee_dir_out: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    knee_line: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    position_mm: np.ndarray | None = None
    jump_s_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    jump_dk: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    arc_id: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    knee_dk: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    block_end_index: np.ndarray = field(init=False, repr=False)
    stop_index: np.ndarray = field(init=False, repr=False)
    knee_index: np.ndarray = field(init=False, repr=False)
    jump_index: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        s = _as_array(self, "s_mm", self.s_mm, float, (-1,))
        n = s.size
        if n < 2:
            raise ValueError("PathSamples.s_mm: need at least 2 samples")
        if s[0] != 0.0 or np.any(np.diff(s) <= 0.0) or not np.all(np.isfinite(s)):
            raise ValueError("PathSamples.s_mm must start at 0 and be strictly increasing")
        for name in ("tangent", "curvature", "dcurvature"):
            _as_array(self, name, getattr(self, name), float, (n, N_AXES))
        _as_array(self, "feed_mm_s", self.feed_mm_s, float, (n,))
        _as_array(self, "line", self.line, np.int64, (n,))
        _as_array(self, "block", self.block, np.int64, (n,))
        ends = _as_array(self, "block_end_s_mm", self.block_end_s_mm, float, (-1,))
        if ends.size == 0 or np.any(np.diff(ends) <= 0.0):
            raise ValueError("PathSamples.block_end_s_mm must be non-empty and strictly increasing")
        if abs(ends[-1] - s[-1]) > 1e-6 * max(1.0, s[-1]):
            raise ValueError(
                f"PathSamples.block_end_s_mm ends at {ends[-1]:.6f} mm, path length is {s[-1]:.6f} mm"
            )
        _as_array(self, "stop_s_mm", self.stop_s_mm, float, (-1,))
        j = _as_array(self, "knee_s_mm", self.knee_s_mm, float, (-1,)).size
        _as_array(self, "knee_dir_in", self.knee_dir_in, float, (j, N_AXES))
        _as_array(self, "knee_dir_out", self.knee_dir_out, float, (j, N_AXES))
        _as_array(self, "knee_line", self.knee_line, np.int64, (j,))
        dk = np.zeros((j, N_AXES)) if np.size(self.knee_dk) == 0 else self.knee_dk
        _as_array(self, "knee_dk", dk, float, (j, N_AXES))
        if self.position_mm is not None:
            _as_array(self, "position_mm", self.position_mm, float, (n, N_AXES))
        h = _as_array(self, "jump_s_mm", self.jump_s_mm, float, (-1,)).size
        _as_array(self, "jump_dk", self.jump_dk, float, (h, N_AXES))
        arc = np.full(n, -1, dtype=np.int64) if np.size(self.arc_id) == 0 else self.arc_id
        _as_array(self, "arc_id", arc, np.int64, (n,))
        for name, what in (("block_end_s_mm", "block end"), ("stop_s_mm", "stop"), ("knee_s_mm", "knee"),
                           ("jump_s_mm", "jump")):
            index = _frozen(self.index_of(getattr(self, name), what))  # each must be a sample
            object.__setattr__(self, what.replace(" ", "_") + "_index", index)

    @property
    def length_mm(self) -> float:
        """Path length L in mm."""
        return float(self.s_mm[-1])

    def feed_at_sorted(self, s_mm: np.ndarray) -> np.ndarray:
        """Programmed feed (N,) mm/s at non-decreasing arc lengths ``s_mm`` (N,), linear between
        samples (``np.interp``; only the samples between ``s_mm[0]`` and ``s_mm[-1]`` are searched)."""
        xp, fp = self.s_mm, self.feed_mm_s
        lo = max(int(np.searchsorted(xp, s_mm[0])) - 1, 0)
        hi = int(np.searchsorted(xp, s_mm[-1], side="right")) + 1
        return np.interp(s_mm, xp[lo:hi], fp[lo:hi])

    def index_of(self, s_mm: np.ndarray, what: str) -> np.ndarray:
        """Indices of the samples at the given arc lengths (each must be a sample, ±1 µm)."""
        s_mm = np.asarray(s_mm, dtype=float)
        idx = np.clip(np.searchsorted(self.s_mm, s_mm), 1, self.s_mm.size - 1)
        nearest = np.where(s_mm - self.s_mm[idx - 1] < self.s_mm[idx] - s_mm, idx - 1, idx)
        off = np.abs(self.s_mm[nearest] - s_mm)
        if np.any(off > 1e-3):
            k = int(np.argmax(off))
            raise ValueError(f"PathSamples: {what} at s = {s_mm[k]:.4f} mm is not on the sample grid")
        return nearest


class PlannerInternalError(RuntimeError):
    """An internal consistency check of the planner failed: a bug, not a user error
    (``plan_feed`` adds a note naming the NC line).  ``s_mm``: where on the path, if known;
    ``piece``: the piece between critical points, until the SOFT planner turns it into ``s_mm``."""

    def __init__(self, message: str, s_mm: float | None = None, piece: int | None = None):
        super().__init__(message)
        self.message = message
        self.s_mm = s_mm
        self.piece = piece


class Profile(enum.Enum):
    """Path acceleration profile (Sinumerik words)."""

    BRISK = "brisk"  # acceleration steps, trapezoidal speed, no jerk limit
    SOFT = "soft"  # jerk-limited path acceleration


class LimitReason(enum.IntEnum):
    """What binds the velocity limit at a sample (``VelocityLimit.reason``)."""

    FEED = 0
    AXIS_VELOCITY = 1
    CENTRIPETAL_ACCEL = 2
    CENTRIPETAL_JERK = 3
    KNEE = 4
    STOP = 5
    CHORD_ERROR = 6
    LOOKAHEAD = 7
    TRANSITION_JERK = 8
    KNEE_JERK = 9


#: The split modes of ``PlannerLimits.accel_split`` (machine key ``controller.accel_split``).
ACCEL_SPLITS = ("exact", "md20602")


@dataclass(frozen=True, slots=True)
class PlannerLimits:
    """Machine limits the planner needs (internal units).

    Attributes
    ----------
    v_max_mm_s, a_max_mm_s2, j_max_mm_s3 : tuple of 3 float
        Per-axis velocity (mm/s), acceleration (mm/s²) and jerk (mm/s³) limits (X, Y, Z).
    max_path_jerk_mm_s3 : float
        Path jerk limit |s⃛| (MD20600), mm/s³.
    accel_split : str
        How the axis limits are shared between the path terms (s̈·T_i, s⃛·T_i) and the
        curvature terms (v²·K_i; 3·v·s̈·K_i + v³·Q_i) of a_i and j_i:

        * "exact" (default): no fixed shares; the planner keeps every axis within a_i and
          j_i exactly (``velocity_limit`` and the axis check of the SOFT/BRISK planners).
        * "md20602": on curved samples (K ≠ 0: arcs, splines, blends) the curvature terms
          may use c·a_i (c = ``curv_effect_on_path_accel``) and c_j·j_i
          (c_j = ``curv_effect_on_path_jerk``), the path terms the rest; straight samples
          keep the full limits.  c = 0 (or c_j = 0) means no reservation: each part alone
          may use the full limit, so the sum may exceed it (``exemption_rules``).
    curv_effect_on_path_accel, curv_effect_on_path_jerk : float
        MD20602 / MD20603 shares, 0 <= c < 1, used with accel_split = "md20602" only.
    max_accel_ovl_factor : float
        Allowed axis velocity jump at a knee as a factor on a_max × IPO cycle (MD32310).
    ipo_cycle_s : float
        Interpolation cycle, s.
    chord_tolerance_mm : float
        Allowed chord error of one IPO step on a curve, mm.
    lookahead_blocks : int
        Number of prepared blocks N; the speed must allow a stop at the end of the last one.
    transition_jerk_mm_s3 : tuple of 3 float, optional
        Axis jerk allowed at block transitions in SOFT (MD32432 PATH_TRANS_JERK_LIM): at a
        curvature jump the axis acceleration v²·K_i steps within one IPO cycle, so the speed
        is capped to v²·|ΔK_i| <= J_i·T_ipo; at a knee the axis velocity jumps by
        v·|ΔT_i|, capped to v·|ΔT_i| <= J_i·T_ipo² (``velocity_limit``).  None: no cap (that
        jerk is not limited); inf on one axis: no cap from that axis.
    """

    v_max_mm_s: tuple[float, float, float]
    a_max_mm_s2: tuple[float, float, float]
    j_max_mm_s3: tuple[float, float, float]
    max_path_jerk_mm_s3: float
    curv_effect_on_path_accel: float = 0.0
    max_accel_ovl_factor: float = 1.0
    ipo_cycle_s: float = 0.001
    chord_tolerance_mm: float = 0.001
    lookahead_blocks: int = 100
    accel_split: str = "exact"
    transition_jerk_mm_s3: tuple[float, float, float] | None = None
    curv_effect_on_path_jerk: float = 0.0

    def __post_init__(self) -> None:
        for name in ("v_max_mm_s", "a_max_mm_s2", "j_max_mm_s3"):
            values = tuple(float(x) for x in getattr(self, name))
            if len(values) != N_AXES or not all(np.isfinite(x) and x > 0.0 for x in values):
                raise MachineConfigError(f"PlannerLimits.{name} must be 3 positive values, got {values}")
            object.__setattr__(self, name, values)
        positive = ("max_path_jerk_mm_s3", "ipo_cycle_s", "chord_tolerance_mm", "max_accel_ovl_factor")
        for name in positive:
            if not float(getattr(self, name)) > 0.0:
                raise MachineConfigError(f"PlannerLimits.{name} must be > 0, got {getattr(self, name)}")
        for name in ("curv_effect_on_path_accel", "curv_effect_on_path_jerk"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise MachineConfigError(f"PlannerLimits.{name} must be in [0, 1), got {getattr(self, name)}")
        if int(self.lookahead_blocks) != self.lookahead_blocks or self.lookahead_blocks < 1:
            raise MachineConfigError(
                f"PlannerLimits.lookahead_blocks must be >= 1, got {self.lookahead_blocks}")
        object.__setattr__(self, "lookahead_blocks", int(self.lookahead_blocks))
        if self.transition_jerk_mm_s3 is not None:
            values = tuple(float(x) for x in self.transition_jerk_mm_s3)
            if len(values) != N_AXES or not all(x > 0.0 for x in values):  # inf: no cap on that axis
                raise MachineConfigError(f"PlannerLimits.transition_jerk_mm_s3 must be 3 positive values, got {values}")
            object.__setattr__(self, "transition_jerk_mm_s3", values)
        if self.accel_split not in ACCEL_SPLITS:
            raise MachineConfigError(
                f"PlannerLimits.accel_split must be one of {ACCEL_SPLITS}, got {self.accel_split!r}")

    @classmethod
    def from_machine(cls, machine) -> "PlannerLimits":
        """Read the limits from a machine model (``machine.axes.x/y/z``, ``machine.controller``)."""
        axes = [machine.axes.x, machine.axes.y, machine.axes.z]
        ctl = machine.controller
        return cls(
            v_max_mm_s=tuple(ax.max_velocity_mm_s for ax in axes),
            a_max_mm_s2=tuple(ax.max_accel_mm_s2 for ax in axes),
            j_max_mm_s3=tuple(ax.max_jerk_mm_s3 for ax in axes),
            max_path_jerk_mm_s3=ctl.max_path_jerk_mm_s3,
            curv_effect_on_path_accel=ctl.curv_effect_on_path_accel,
            curv_effect_on_path_jerk=getattr(ctl, "curv_effect_on_path_jerk", 0.0),
            max_accel_ovl_factor=ctl.max_accel_ovl_factor,
            ipo_cycle_s=ctl.ipo_cycle_s,
            chord_tolerance_mm=ctl.chord_tolerance_mm,
            lookahead_blocks=ctl.lookahead_blocks,
            accel_split=getattr(ctl, "accel_split", "exact"),
            transition_jerk_mm_s3=(None if all(getattr(ax, "transition_jerk_mm_s3", None) is None for ax in axes)
                                   else tuple(math.inf if getattr(ax, "transition_jerk_mm_s3", None) is None
                                              else ax.transition_jerk_mm_s3 for ax in axes)),
        )

    @property
    def exact(self) -> bool:
        """True for accel_split = "exact" (the planner solves the split, no fixed shares)."""
        return self.accel_split == "exact"

    def shares(self) -> tuple[float, float, float, float]:
        """(curvature accel share, path accel share, curvature jerk share, path jerk share) of
        the axis limits on curved samples.

        "md20602" with c > 0: (c, 1 - c) for the acceleration, (c_j, 1 - c_j) for the jerk;
        c = 0 there (no reservation) and "exact": (1, 1), each part may use the whole limit
        on its own ("exact" then makes the sum fit by its axis check).
        """
        out = []
        for c in (self.curv_effect_on_path_accel, self.curv_effect_on_path_jerk):
            reserve = self.accel_split == "md20602" and c > 0.0
            out.extend((c, 1.0 - c) if reserve else (1.0, 1.0))
        return tuple(out)

    @property
    def exemption_rules(self) -> tuple[str, ...]:
        """Machine rules under which a planned set-point may exceed an axis limit.

        "md20602_no_reservation": accel_split = "md20602" with MD20602 = 0, the path and
        centripetal accelerations each use up to a_i on curved elements, their sum may
        exceed it; "md20603_no_reservation" likewise for the jerk (MD20603 = 0).  (Knees and
        curvature jumps have their own rules, MD32310 and MD32432.)
        """
        if self.accel_split != "md20602":
            return ()
        names = []
        if self.curv_effect_on_path_accel == 0.0:
            names.append("md20602_no_reservation")
        if self.curv_effect_on_path_jerk == 0.0:
            names.append("md20603_no_reservation")
        return tuple(names)


@dataclass(frozen=True, slots=True, eq=False)
class VelocityLimit:
    """The velocity-limit curve v_lim(s) and what binds it, plus the 1-D path limits.

    Attributes
    ----------
    s_mm : ndarray, shape (N,)
        The sample grid.
    v_mm_s : ndarray, shape (N,)
        Upper bound of the path speed at each sample, mm/s.
    reason : ndarray of int8, shape (N,)
        ``LimitReason`` code of the binding cap.
    axis : ndarray of int8, shape (N,)
        Binding axis (0, 1, 2) or -1 when the cap is not per axis.
    line : ndarray of int, shape (N,)
        NC line of each sample.
    a_path_mm_s2 : ndarray, shape (N,)
        Path acceleration limit |s̈| at each sample, mm/s².
    j_path_mm_s3 : ndarray, shape (N,)
        Path jerk limit |s⃛| at each sample, mm/s³.
    """

    s_mm: np.ndarray
    v_mm_s: np.ndarray
    reason: np.ndarray
    axis: np.ndarray
    line: np.ndarray
    a_path_mm_s2: np.ndarray
    j_path_mm_s3: np.ndarray

    def __post_init__(self) -> None:
        for name in self.__slots__:
            _frozen(getattr(self, name))

    def why(self, s_mm: float) -> tuple[LimitReason, int, int, float]:
        """(reason, axis, NC line, v_lim in mm/s) at the sample nearest to ``s_mm``."""
        k = int(np.clip(np.searchsorted(self.s_mm, s_mm), 0, self.s_mm.size - 1))
        if k > 0 and s_mm - self.s_mm[k - 1] < self.s_mm[k] - s_mm:
            k -= 1
        return LimitReason(int(self.reason[k])), int(self.axis[k]), int(self.line[k]), float(self.v_mm_s[k])


def _lookup(starts: np.ndarray, x: np.ndarray, sorted_input: bool) -> np.ndarray:
    """``searchsorted(starts, x, side="right") − 1``, merged for a sorted 1-D ``x``."""
    if not sorted_input:
        return np.searchsorted(starts, x, side="right") - 1
    return searchsorted_sorted(starts, x, side="right") - 1


@dataclass(frozen=True, slots=True, eq=False)
class FeedPlan:
    """Motion along the path s(t) as piecewise-constant-jerk pieces.

    Piece k starts at ``t0_s[k]`` in state (``s0_mm``, ``v0_mm_s``, ``a0_mm_s2``) and runs for
    ``piece_duration_s[k]`` with constant jerk ``j_mm_s3[k]``.  All arrays have shape (P,).

    Attributes
    ----------
    duration_s : float
        Total duration (the cycle time of the motion), s.
    length_mm : float
        Path length L, mm.
    profile : Profile
        BRISK or SOFT.
    limit : VelocityLimit
        The velocity-limit curve the plan respects (for "why is it slow here?").
    line_start_s_mm, line_no : ndarray, shape (R,)
        Line lookup: from ``line_start_s_mm[r]`` on, the NC line is ``line_no[r]``.
    """

    t0_s: np.ndarray
    s0_mm: np.ndarray
    v0_mm_s: np.ndarray
    a0_mm_s2: np.ndarray
    j_mm_s3: np.ndarray
    piece_duration_s: np.ndarray
    duration_s: float
    length_mm: float
    profile: Profile
    limit: VelocityLimit
    line_start_s_mm: np.ndarray
    line_no: np.ndarray

    def __post_init__(self) -> None:
        for name in ("t0_s", "s0_mm", "v0_mm_s", "a0_mm_s2", "j_mm_s3", "piece_duration_s",
                     "line_start_s_mm", "line_no"):
            _frozen(getattr(self, name))

    def sample(self, t_s: np.ndarray, sorted_input: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate the plan at times ``t_s`` (any shape, s); outside [0, duration] it holds.

        ``sorted_input``: the caller promises ``t_s`` is 1-D and non-decreasing; the piece
        lookup then searches only the pieces between ``t_s[0]`` and ``t_s[-1]`` (same result,
        cache-friendly on long plans).

        Returns
        -------
        s_mm, v_mm_s, a_mm_s2, j_mm_s3 : ndarray, same shape as ``t_s``
        """
        t_in = np.asarray(t_s, dtype=float)
        if t_in.ndim == 0:
            return tuple(x[0] for x in self.sample(t_in.reshape(1)))
        t = np.clip(t_in, 0.0, self.duration_s)
        k = np.clip(_lookup(self.t0_s, t, sorted_input), 0, self.t0_s.size - 1)
        tau = np.minimum(t - np.take(self.t0_s, k), np.take(self.piece_duration_s, k))
        j = np.take(self.j_mm_s3, k)
        a0 = np.take(self.a0_mm_s2, k)
        v0 = np.take(self.v0_mm_s, k)
        a = a0 + j * tau
        v = v0 + tau * (a0 + 0.5 * j * tau)
        s = np.take(self.s0_mm, k) + tau * (v0 + tau * (0.5 * a0 + j * tau * (1.0 / 6.0)))
        np.minimum(s, self.length_mm, out=s)
        end = t_in >= self.duration_s
        if end.any():
            s[end] = self.length_mm
            v[end] = a[end] = j[end] = 0.0
        return s, v, a, j

    def line_at(self, s_mm: np.ndarray, sorted_input: bool = False) -> np.ndarray:
        """NC line at arc lengths ``s_mm`` (any shape; ``sorted_input`` as in :meth:`sample`)."""
        r = _lookup(self.line_start_s_mm, np.asarray(s_mm, dtype=float), sorted_input)
        return self.line_no[np.clip(r, 0, self.line_no.size - 1)]
