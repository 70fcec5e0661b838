"""Step 3 of a line: resolve its sorted words into the line's next modal values (:class:`Resolution`).

One handler per G group (:data:`G_GROUP_HANDLERS`, keyed by the group names of
:mod:`controller.nc.gcodes`), one per modelled Sinumerik keyword
(:data:`KEYWORD_HANDLERS`), then the named modal addresses (``ADIS= CTOL=
OTOL=``), the calls (``CYCLE832``, ``SPLINEPATH``, ...) and the feed and
spindle speed.  Handlers write the :class:`Resolution` and this line's scalar
changes (``state.line_changes``); the committed state is not touched (see
:mod:`controller.nc.state`).  Words apply in line order; handlers that read
the modal length unit read the committed one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from controller.nc.block_error import BlockError, ProgramEnd
from controller.nc.blocks import Compressor, DistanceMode, Dynamics, PathMode, Plane, SplineBoundary, Units, Vec3
from controller.nc.canned import CYCLES
from controller.nc.coordinates import ZERO_MM
from controller.nc.expr import evaluate
from controller.nc.gcodes import SINUMERIK_KEYWORDS, Dialect
from controller.nc.motion_blocks import stop_block
from controller.nc.sorting import SortedWords
from controller.nc.state import SPLINE_MOTIONS, ReaderState
from controller.nc.words import ADDR, ASCII_UPPER, Word, split_args
from controller.units import MM_PER_INCH

PLANES = {"XY": Plane.XY, "ZX": Plane.ZX, "YZ": Plane.YZ}
PATH_MODES = {
    "G60": PathMode.EXACT_STOP, "G64": PathMode.CONTINUOUS, "G641": PathMode.ROUND_DISTANCE,
    "G642": PathMode.ROUND_TOLERANCE, "G645": PathMode.ROUND_TANGENT,
    "G64_EXACT_PATH": PathMode.CONTINUOUS,
}
SPLINE_BOUNDARIES = {
    "BAUTO": ("spline_begin", SplineBoundary.AUTO), "BNAT": ("spline_begin", SplineBoundary.NATURAL),
    "BTAN": ("spline_begin", SplineBoundary.TANGENT), "EAUTO": ("spline_end", SplineBoundary.AUTO),
    "ENAT": ("spline_end", SplineBoundary.NATURAL), "ETAN": ("spline_end", SplineBoundary.TANGENT),
}


@dataclass(slots=True)
class Resolution:
    """What one line programs, before the commit.

    ``motion`` is the next modal motion meaning; ``incremental``,
    ``length_scale`` (mm per program length unit), ``feed_scale`` (mm per
    program feed length unit), ``offset`` (mm) and ``feed_mm_min`` (program
    units per minute) the line's values of those modal states;
    ``modal_changes`` are :class:`~controller.nc.blocks.Modal` field changes.
    The flags say what kind of block the line makes.
    """

    words: SortedWords
    motion: str
    incremental: bool
    length_scale: float
    feed_scale: float
    offset: Vec3
    feed_mm_min: float | None = None
    modal_changes: dict[str, object] = field(default_factory=dict)
    machine_coords: bool = False  # G53 / G153 / SUPA: absolute values without the offset
    exact_stop: bool = False  # G9
    dwell: bool = False  # G4
    axis_words_are_offsets: str = ""  # "TRANS" / "ATRANS" / "G92" / "G10": the axis words set an offset
    reference_return: str = ""  # "G28" / "G30": via the intermediate point to the reference position
    new_motion_started: bool = False  # a motion word in this block (starts a NURBS, ...)
    cycle_call: Word | None = None  # Sinumerik CYCLE84(...): its moves follow the block


Handler = Callable[[ReaderState, Resolution, str, Word], None]


def resolve(state: ReaderState, words: SortedWords) -> Resolution:
    """Step 3: the :class:`Resolution` of one line's sorted ``words``; raises BlockError or ProgramEnd (RET)."""
    # the line's assignments are visible to its later expressions (CYCLE832 arguments, control flow)
    state.line_vars = {w.key: w.value for w in words.assigns}
    res = Resolution(words, state.motion, state.incremental, state.length_scale, state.feed_scale, state.offset)
    for group, (meaning, w) in words.gwords.items():
        G_GROUP_HANDLERS[group](state, res, meaning, w)
    for w in words.keywords:
        KEYWORD_HANDLERS.get(w.key, _keyword_other)(state, res, w)
    if state.dialect is Dialect.SINUMERIK:
        _named_modals(state, words.addr, res.modal_changes)
    modal_call = any(k.key == "MCALL" for k in words.keywords)  # MCALL CYCLE84: not simulated (warned)
    for w in words.calls:
        if w.kind != ADDR and w.key == "CYCLE84" and not modal_call:
            res.cycle_call = w
            continue
        _call(state, w, res.modal_changes)
    # feed and spindle speed (a Sinumerik G4 block's F and S are the dwell, not modal values)
    iso, addr = state.iso, words.addr
    res.feed_mm_min = state.feed_mm_min
    fw = addr.get("F")
    if fw is not None and not (res.dwell and not iso):
        if fw.value <= 0 and not (iso and res.dwell):
            raise BlockError(f"feed must be positive, not {fw.value:g}", fw)
        res.feed_mm_min = fw.value
    if "S" in addr and not (res.dwell and not iso):
        state.line_changes["spindle_rpm"] = abs(addr["S"].value)
    _spindle(state, words.mcodes, res.modal_changes)
    return res


def _spindle(state: ReaderState, mcodes: list[tuple[int, Word]], modal_changes: dict[str, object]) -> None:
    """The line's commanded spindle speed (``Modal.spindle_rpm``): M3 +S, M4 -S, M5 0; an S word
    changes the speed of a running spindle.  It takes effect at the start of the line's block
    (its feed move then waits for the spindle, see :mod:`controller.path.events`)."""
    direction = state.spindle_direction
    for code, _w in mcodes:
        if code in (3, 4, 5):
            direction = {3: 1, 4: -1, 5: 0}[code]
    if direction != state.spindle_direction:
        state.line_changes["spindle_direction"] = direction
    rpm = direction * state.get("spindle_rpm")
    if rpm != state.modal.spindle_rpm:
        modal_changes["spindle_rpm"] = rpm


# ------------------------------------------------------------------ G groups
def _g_motion(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    if meaning in CYCLES and state.motion not in CYCLES:
        state.line_changes["motion_before_cycle"] = state.motion
    res.motion = meaning
    res.new_motion_started = True


def _g_plane(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    res.modal_changes["plane"] = PLANES[meaning]


def _g_distance(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    res.incremental = meaning == "INC"
    res.modal_changes["distance"] = DistanceMode.INCREMENTAL if res.incremental else DistanceMode.ABSOLUTE


def _g_units(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    if meaning == "MM":
        res.length_scale = res.feed_scale = 1.0
        res.modal_changes["units"] = Units.MM
    else:
        res.length_scale = MM_PER_INCH
        # Sinumerik G70 converts geometry only; G700 and ISO G20 also the feed
        res.feed_scale = 1.0 if meaning == "INCH_GEOMETRY" else MM_PER_INCH
        res.modal_changes["units"] = Units.INCH


def _g_path(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    res.modal_changes["path_mode"] = PATH_MODES[meaning]
    if state.dialect is Dialect.LINUXCNC and meaning == "G64":
        _linuxcnc_g64(state, res.words.addr, res.modal_changes)


def _g_stop(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    res.exact_stop = True


def _g_dwell(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    res.dwell = True


def _g_feedmode(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    if meaning == "INVERSE":
        raise BlockError("inverse-time feed G93 is not supported", w)
    state.line_changes["feed_per_rev"] = meaning == "PER_REV"


def _g_arcmode(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    state.line_changes["arc_center_absolute"] = meaning == "ABS"


def _g_frame(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    if meaning == "MACHINE":
        res.machine_coords = True
    elif meaning == "REFERENCE":
        res.reference_return = "G28"
    elif meaning == "REFERENCE2":
        res.reference_return = "G30"
    elif meaning == "SET_POSITION":
        res.axis_words_are_offsets = "G92"
    elif meaning == "CANCEL_POSITION":  # G92.1: back to the work offset alone
        res.offset = state.get("work_offset")
        state.line_changes["offset"] = res.offset


def _g_workoffset(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    """G54 … G59 (Sinumerik G54 … G57, G500 none): the work offset from the machine's setup
    (or G10 L2); the programmable offset (TRANS, G92) stays on top of it."""
    new = ZERO_MM if meaning == "G500" else state.work_table.get(meaning, ZERO_MM)
    old = state.get("work_offset")
    res.offset = tuple(res.offset[i] - old[i] + new[i] for i in range(3))
    state.line_changes["work_offset"] = new
    state.line_changes["work_name"] = meaning
    state.line_changes["offset"] = res.offset


def _g_data(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    """G10: data setting; its axis words are data, not a move.  ``G10 L2 P1..P6 X Y Z`` sets
    the work offset G54..G59 (absolute, or added in G91); other forms are not simulated."""
    res.axis_words_are_offsets = "G10"


def _g_cycle_cancel(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    # G80 ends the cycle; axis words then use the motion that was active before it
    # (Fanuc keeps group 01 apart from the cycles of group 09)
    if "motion" not in res.words.gwords and res.motion in CYCLES:
        res.motion = state.motion_before_cycle


def _g_retract(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    state.line_changes["retract_to_r"] = meaning == "R"


def _g_lookahead(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    """Fanuc G05.1 Q1/Q0 (AI contour control) and G08 P1/P0 (preview): look-ahead on or off."""
    key = "Q" if meaning == "AICC" else "P"
    v = res.words.addr.pop(key, None)
    if v is None or v.value not in (0.0, 1.0):
        raise BlockError(f"{w.text} needs {key}1 (on) or {key}0 (off)", w)
    res.modal_changes["lookahead"] = v.value == 1.0


def _g_nurbs_end(state: ReaderState, res: Resolution, meaning: str, w: Word) -> None:
    if state.motion != "NURBS_LCNC":
        raise BlockError("G5.3 without an open G5.2 NURBS", w)
    res.motion = "G1"


# Every group of the G tables except the ones sorting ends (noop, warn, refused).
G_GROUP_HANDLERS: dict[str, Handler] = {
    "motion": _g_motion, "plane": _g_plane, "distance": _g_distance, "units": _g_units, "path": _g_path,
    "stop": _g_stop, "dwell": _g_dwell, "feedmode": _g_feedmode, "arcmode": _g_arcmode, "frame": _g_frame,
    "cycle_cancel": _g_cycle_cancel, "retract": _g_retract, "lookahead": _g_lookahead,
    "nurbs_end": _g_nurbs_end, "workoffset": _g_workoffset, "data": _g_data,
}


def _linuxcnc_g64(state: ReaderState, addr: dict[str, Word], modal_changes: dict[str, object]) -> None:
    """LinuxCNC ``G64 P<tolerance> [Q<naive CAM tolerance>]``: blending within the tolerance P."""
    p = addr.pop("P", None)
    q = addr.pop("Q", None)
    if p is not None:
        if p.value < 0:
            raise BlockError("G64 P tolerance must not be negative", p)
        modal_changes["path_mode"] = PathMode.ROUND_TOLERANCE
        modal_changes["contour_tolerance_mm"] = p.value * state.length_scale
    if q is not None and q.value > 0:
        state.warn("G64 Q (naive CAM tolerance) is not simulated", q.column, q.text, key="G64 Q")


# ------------------------------------------------------------------ keywords
KeywordHandler = Callable[[ReaderState, Resolution, Word], None]


def _kw_spline(state: ReaderState, res: Resolution, w: Word) -> None:
    if "motion" in res.words.gwords:
        raise BlockError(f"{w.key} and {res.words.gwords['motion'][1].text} in one block", w)
    res.motion = w.key
    res.new_motion_started = True


def _kw_boundary(state: ReaderState, res: Resolution, w: Word) -> None:
    field_name, value = SPLINE_BOUNDARIES[w.key]
    res.modal_changes[field_name] = value


def _kw_dynamics(state: ReaderState, res: Resolution, w: Word) -> None:
    res.modal_changes["dynamics"] = Dynamics[w.key]


def _kw_feedforward(state: ReaderState, res: Resolution, w: Word) -> None:
    res.modal_changes["feedforward"] = w.key == "FFWON"


def _kw_compressor(state: ReaderState, res: Resolution, w: Word) -> None:
    res.modal_changes["compressor"] = Compressor(w.key)


def _kw_frame(state: ReaderState, res: Resolution, w: Word) -> None:
    res.axis_words_are_offsets = w.key


def _kw_supa(state: ReaderState, res: Resolution, w: Word) -> None:
    res.machine_coords = True


def _kw_ret(state: ReaderState, res: Resolution, w: Word) -> None:
    raise ProgramEnd([stop_block(state, res.words.block_number, "M17")])


def _keyword_other(state: ReaderState, res: Resolution, w: Word) -> None:
    """A keyword the reader does not model: a no-op, a warning, or refused (see ``SINUMERIK_KEYWORDS``)."""
    kind, description = SINUMERIK_KEYWORDS.get(w.key, ("call", ""))
    if state.iso:
        raise BlockError(f"unknown word {w.key}", w)
    if kind == "refused":
        raise BlockError(f"{description} is not supported by vcnc", w)
    if kind == "noop":
        return
    if kind == "warn":
        state.warn(description, w.column, w.key, key=w.key)
        return
    state.warn(f"subprogram call {w.key} is not simulated (no-op)", w.column, w.key, key=f"call {w.key}")


KEYWORD_HANDLERS: dict[str, KeywordHandler] = {
    **{name: _kw_spline for name in SPLINE_MOTIONS},
    **{name: _kw_boundary for name in SPLINE_BOUNDARIES},
    "SOFT": _kw_dynamics, "BRISK": _kw_dynamics, "DRIVE": _kw_dynamics,
    "FFWON": _kw_feedforward, "FFWOF": _kw_feedforward,
    "COMPON": _kw_compressor, "COMPCURV": _kw_compressor, "COMPCAD": _kw_compressor, "COMPOF": _kw_compressor,
    "TRANS": _kw_frame, "ATRANS": _kw_frame, "SUPA": _kw_supa, "RET": _kw_ret,
}


# ----------------------------------------------------- named modals, calls
def _named_modals(state: ReaderState, addr: dict[str, Word], modal_changes: dict[str, object]) -> None:
    """Sinumerik ``ADIS=`` (mm), ``CTOL=`` (mm), ``OTOL=`` (degrees); the G0 variants warn."""
    for key, field_name in (("ADIS", "rounding_distance_mm"), ("CTOL", "contour_tolerance_mm"),
                            ("OTOL", "orientation_tolerance_deg")):
        w = addr.get(key)
        if w is not None:
            if w.value < 0:
                raise BlockError(f"{key}={w.value:g} must not be negative", w)
            scale = 1.0 if key == "OTOL" else state.length_scale
            modal_changes[field_name] = w.value * scale
    for key in ("ADISPOS", "CTOLG0", "OTOLG0"):
        if key in addr:
            state.warn(f"{key} (rapid rounding) is not simulated", addr[key].column, addr[key].text, key=key)


def _call(state: ReaderState, w: Word, modal_changes: dict[str, object]) -> None:
    """A call ``NAME(args)`` or Sinumerik ``L<n>``: CYCLE832 is modelled, the others are no-ops."""
    name = w.key
    if w.kind == ADDR:  # Sinumerik L54
        state.warn(f"subprogram call L{w.value:g} is not simulated (no-op)", w.column, w.text,
                   key=f"L{w.value:g}")
        return
    if name == "MSG" or name == "SETMS":
        return
    if name == "SPLINEPATH":
        axes = [a.strip() for a in w.args.split(",")[1:]]
        bad = [a for a in axes if a not in ("X", "Y", "Z")]
        if bad:
            raise BlockError(f"SPLINEPATH axis {bad[0]} is not simulated (only X, Y, Z)", w)
        return
    if name == "CYCLE832":
        _cycle832(state, w, modal_changes)
        return
    state.warn(f"call {name}(...) is not simulated (no-op)", w.column, w.key, key=f"call {name}")


def _cycle832(state: ReaderState, w: Word, modal_changes: dict[str, object]) -> None:
    """CYCLE832(_TOL, _TOLM, ...): high-speed settings.  Documented model:

    tolerance > 0 and mode != 0: SOFT, COMPCAD, G642 with CTOL = tolerance;
    mode 0 (deselect): G64, COMPOF, machine tolerance.
    """
    args = split_args(w.args)
    values = []
    for text in args[:2]:
        if not text.strip():
            values.append(None)
            continue
        v, _end = evaluate(text.translate(ASCII_UPPER), 0, False, state.lookup)
        values.append(v)
    tol = values[0] if values else None
    mode = values[1] if len(values) > 1 else 1.0
    if mode is not None and int(mode) % 10 == 0 or (tol is not None and tol <= 0):
        modal_changes.update(path_mode=PathMode.CONTINUOUS, compressor=Compressor.OFF,
                             contour_tolerance_mm=None)
        return
    modal_changes.update(dynamics=Dynamics.SOFT, compressor=Compressor.COMPCAD,
                         path_mode=PathMode.ROUND_TOLERANCE)
    if tol is not None:
        modal_changes["contour_tolerance_mm"] = tol * state.length_scale
    state.warn("CYCLE832 sets SOFT, COMPCAD and G642 with CTOL = its tolerance", w.column, w.key,
               key="CYCLE832")
