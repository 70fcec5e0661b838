"""Step 4's builders: the blocks a resolved line makes (line, arc, spline point, dwell, stop, cycle).

Each builder reads the committed state (the block starts at ``state.pos``) and
this line's values, records the line's spline/cycle changes in
``state.line_changes``, and raises :class:`~controller.nc.block_error.BlockError`
for what the user must fix.  Lengths are mm (already scaled from program units
by the caller's ``length_scale``), feeds mm/s, times s.
"""

from __future__ import annotations

from controller.nc.block_error import BlockError
from controller.nc.blocks import ArcData, Block, Modal, Motion, Plane, SplineData, SplineKind, Vec3
from controller.nc.canned import CYCLES, ISO_COARSE_PITCH_MM, CycleState, cycle84_moves, expand_hole
from controller.nc.coordinates import words_target_mm
from controller.nc.expr import evaluate
from controller.nc.gcodes import Dialect
from controller.nc.state import SPLINE_MOTIONS, ReaderState
from controller.nc.words import ASCII_UPPER, Word, split_args
from controller.units import MS_PER_S, S_PER_MIN

Addresses = dict[str, Word]


def path_feed_mm_s(state: ReaderState, feed_mm_min: float | None, feed_scale: float, motion: str,
              addr: Addresses) -> float:
    """Path feed (mm/s) of a ``motion`` block from the line's F (program units/min, or per rev with G95).

    A rapid takes the modal F as it is (0 without one); a feed motion needs a
    positive F, and with G95 a spindle speed.
    """
    if motion == "G0":
        return (feed_mm_min or 0.0) * feed_scale / S_PER_MIN
    if feed_mm_min is None or feed_mm_min <= 0:
        w = next((addr[k] for k in ("X", "Y", "Z", "I", "J", "K") if k in addr), None)
        raise BlockError(f"no feed programmed for {motion} (F missing)", w,
                         column=0, text=state.line_text.strip())
    feed = feed_mm_min * feed_scale
    if state.get("feed_per_rev"):
        rpm = state.get("spindle_rpm")
        if rpm <= 0:
            raise BlockError("feed per revolution G95 without a spindle speed S", addr.get("F"),
                             column=0, text=state.line_text.strip())
        feed *= rpm
        state.warn("feed per revolution G95 converted with the programmed spindle speed", key="G95")
    return feed / S_PER_MIN


def motion_block(state: ReaderState, motion: str, end: Vec3, feed: float, modal: Modal, addr: Addresses,
                 exact_stop: bool, block_number: int | None, new_motion_started: bool,
                 length_scale: float) -> Block:
    """The block of a G0/G1/G2/G3 or spline-mode line from ``state.pos`` to ``end`` (mm), ``feed`` in mm/s."""
    loc = state.location()
    start = state.pos
    if motion in ("G0", "G1"):
        state.end_spline()
        return Block(loc, Motion.RAPID if motion == "G0" else Motion.LINEAR, start, end, feed,
                     modal, exact_stop=exact_stop, block_number=block_number)
    if motion in ("G2", "G3"):
        state.end_spline()
        arc = arc_data(state, addr, start, end, modal.plane, length_scale)
        return Block(loc, Motion.ARC_CW if motion == "G2" else Motion.ARC_CCW, start, end, feed,
                     modal, arc=arc, exact_stop=exact_stop, block_number=block_number)
    spline = spline_data(state, motion, addr, start, end, modal, length_scale, new_motion_started)
    return Block(loc, Motion.SPLINE, start, end if spline.has_point else start, feed, modal,
                 spline=spline, exact_stop=exact_stop, block_number=block_number)


def arc_data(state: ReaderState, addr: Addresses, start: Vec3, end: Vec3, plane: Plane,
             length_scale: float) -> ArcData:
    """Centre (I J K) or radius (Sinumerik CR=, ISO R) and extra turns of an arc from ``start`` to ``end`` (mm).

    The centre words are relative to ``start`` unless ``AC()`` or LinuxCNC G90.1
    makes them absolute; the word normal to the plane is ignored (warning).
    """
    iso = state.iso
    normal = plane.axes[2]
    radius_word = addr.get("CR") if not iso else addr.get("R")
    centre_words = [addr.get(k) for k in ("I", "J", "K")]
    turns = 0
    tw = addr.get("TURN") if not iso else addr.get("P")
    if tw is not None:
        if tw.value != int(tw.value) or tw.value < (0 if not iso else 1):
            raise BlockError(f"number of turns must be a whole number ≥ {0 if not iso else 1}", tw)
        turns = int(tw.value) - (1 if iso else 0)
    if radius_word is not None:
        if any(w is not None for w in centre_words):
            w = next(w for w in centre_words if w is not None)
            raise BlockError(f"arc with both a radius ({radius_word.key}) and a centre ({w.key})", w)
        r = radius_word.value * length_scale
        if r == 0:
            raise BlockError("arc radius must not be 0", radius_word)
        if start == end:
            raise BlockError("a full circle cannot be programmed with a radius: use a centre", radius_word)
        return ArcData(center_mm=None, radius_mm=r, turns=turns)
    if all(w is None for w in centre_words):
        raise BlockError("arc needs a centre (I J K) or a radius " + ("(R)" if iso else "(CR=)"),
                         column=0, text=state.line_text.strip())
    w = centre_words[normal]
    if w is not None:
        state.warn(f"{w.key} is normal to the working plane and is ignored for the arc centre",
                   w.column, w.text, key=f"arc normal {w.key}")
        centre_words[normal] = None
    centre = words_target_mm(start, (centre_words[0], centre_words[1], centre_words[2]), length_scale,
                             state.offset, not state.get("arc_center_absolute"))
    return ArcData(center_mm=centre, radius_mm=None, turns=turns)


def spline_data(state: ReaderState, motion: str, addr: Addresses, start: Vec3, end: Vec3, modal: Modal,
                length_scale: float, new_motion_started: bool) -> SplineData:
    """Per-block data of a spline point (BSPLINE/CSPLINE/ASPLINE, LinuxCNC G5/G5.1/G5.2, Fanuc G6.2).

    ``start``, ``end``: the block's end points, absolute mm; ``length_scale``: mm per program
    unit (25.4 in inch mode), applied to PL= and the G5 control offsets."""
    kind = SPLINE_MOTIONS[motion]
    # Consecutive blocks of one kind continue the curve (re-programming BSPLINE does not
    # start a new one); G5/G5.1 blocks are separate curves; NURBS start at G5.2 / G6.2 P.
    starts_curve = not state.spline_open or state.spline_kind is not kind or kind in (
        SplineKind.CUBIC_BEZIER, SplineKind.QUADRATIC_BSPLINE)
    changes = state.line_changes
    degree = state.spline_degree
    weight, knot_interval, knot = 1.0, None, None
    control: tuple = ()
    has_point = True
    if kind is SplineKind.BSPLINE:
        degree = spline_degree_word(state, addr)
        pw = addr.get("PW")
        if pw is not None:
            if not 0.0 <= pw.value <= 3.0:
                raise BlockError(f"point weight PW={pw.value:g}: must be between 0 and 3", pw)
            weight = pw.value
        pl = addr.get("PL")
        if pl is not None:
            if pl.value <= 0:
                raise BlockError(f"knot interval PL={pl.value:g}: must be positive", pl)
            knot_interval = pl.value * length_scale
    elif kind is SplineKind.CUBIC_BEZIER:
        if modal.plane is not Plane.XY:
            raise BlockError("G5 cubic spline needs the XY plane (G17)", column=0, text="G5")
        p, q = addr.get("P"), addr.get("Q")
        if p is None or q is None:
            raise BlockError("G5 needs P and Q (end control point offset)", column=0, text="G5")
        i, j = addr.get("I"), addr.get("J")
        if i is None or j is None:
            if state.g5_last_pq is None or not state.spline_open or (i is not None) != (j is not None):
                raise BlockError("G5 needs I and J on the first block of a curve", column=0, text="G5")
            ij = (-state.g5_last_pq[0], -state.g5_last_pq[1])
        else:
            ij = (i.value * length_scale, j.value * length_scale)
        pq = (p.value * length_scale, q.value * length_scale)
        control = ((start[0] + ij[0], start[1] + ij[1], start[2]), (end[0] + pq[0], end[1] + pq[1], end[2]))
        changes["g5_last_pq"] = pq
        degree = 3
    elif kind is SplineKind.QUADRATIC_BSPLINE:
        if modal.plane is not Plane.XY:
            raise BlockError("G5.1 quadratic spline needs the XY plane (G17)", column=0, text="G5.1")
        i, j = addr.get("I"), addr.get("J")
        if i is None and j is None:
            raise BlockError("G5.1 needs I and/or J (control point offset)", column=0, text="G5.1")
        ij = ((i.value if i else 0.0) * length_scale, (j.value if j else 0.0) * length_scale)
        control = ((start[0] + ij[0], start[1] + ij[1], start[2]),)
        degree = 2
    elif kind in (SplineKind.CSPLINE, SplineKind.ASPLINE):
        degree = 3
    elif motion == "NURBS_LCNC":
        lw = addr.get("L")
        if new_motion_started:
            if lw is None or lw.value != int(lw.value) or lw.value < 2:
                raise BlockError("G5.2 needs the order L (a whole number ≥ 2)", lw, column=0, text="G5.2")
            changes["nurbs_order"] = int(lw.value)
        pw = addr.get("P")
        weight = pw.value if pw is not None else 1.0
        if weight <= 0:
            raise BlockError(f"NURBS weight P={weight:g} must be positive", pw)
        degree = state.get("nurbs_order") - 1
        starts_curve = new_motion_started
    else:  # Fanuc G6.2
        pw, kw, rw = addr.get("P"), addr.get("K"), addr.get("R")
        if pw is not None:
            if pw.value != int(pw.value) or not 2 <= pw.value <= 6:
                raise BlockError(f"NURBS order P={pw.value:g}: must be a whole number 2..6", pw)
            changes["nurbs_order"] = int(pw.value)
            starts_curve = True
        elif not state.spline_open:
            raise BlockError("G6.2 NURBS needs the order P on its first block", column=0, text="G6.2")
        else:
            starts_curve = False
        if kw is None:
            raise BlockError("G6.2 NURBS block needs a knot K", column=0, text="G6.2")
        knot = kw.value
        weight = rw.value if rw is not None else 1.0
        if weight <= 0:
            raise BlockError(f"NURBS weight R={weight:g} must be positive", rw)
        has_point = any(k in addr for k in ("X", "Y", "Z"))
        degree = state.get("nurbs_order") - 1
    changes["spline_degree"] = degree
    changes["spline_kind"] = kind
    changes["spline_open"] = True
    return SplineData(kind=kind, degree=degree, weight=weight, knot_interval_mm=knot_interval, knot=knot,
                      has_point=has_point, control_mm=control, starts_curve=starts_curve)


def spline_degree_word(state: ReaderState, addr: Addresses) -> int:
    """BSPLINE degree: SD= of this block (recorded for the curve), else the one programmed for this curve."""
    sd = addr.get("SD")
    if sd is None:
        return state.spline_degree
    if sd.value not in (2.0, 3.0):
        raise BlockError(f"spline degree SD={sd.value:g}: must be 2 or 3", sd)
    state.line_changes["spline_degree"] = int(sd.value)
    return int(sd.value)


def dwell_block(state: ReaderState, addr: Addresses) -> Block:
    """A G4 block: Sinumerik F (s) or S (spindle revolutions), Fanuc X/U (s) or P (ms), LinuxCNC P (s)."""
    dialect = state.dialect
    if dialect is Dialect.SINUMERIK:
        if "F" in addr:
            seconds = addr["F"].value
        elif "S" in addr:
            rpm = state.spindle_rpm
            if rpm <= 0:
                raise BlockError("G4 S (spindle revolutions) without a spindle speed", addr["S"])
            seconds = addr["S"].value / rpm * S_PER_MIN
        else:
            raise BlockError("G4 needs F (seconds) or S (spindle revolutions)", column=0, text="G4")
    elif dialect is Dialect.FANUC:
        if "X" in addr:
            seconds = addr["X"].value
        elif "P" in addr:
            seconds = addr["P"].value / MS_PER_S
        elif "U" in addr:
            seconds = addr["U"].value
        else:
            raise BlockError("G4 needs P (milliseconds) or X (seconds)", column=0, text="G4")
    else:
        if "P" not in addr:
            raise BlockError("G4 needs P (seconds)", column=0, text="G4")
        seconds = addr["P"].value
    if seconds < 0:
        raise BlockError(f"dwell time must not be negative ({seconds:g} s)", column=0, text="G4")
    return Block(state.location(), Motion.DWELL, state.pos, state.pos, _modal_feed_mm_s(state), state.modal,
                 dwell_s=seconds)


def stop_block(state: ReaderState, block_number: int | None, code: str) -> Block:
    """A STOP block at ``state.pos`` for ``code`` (``"M0"``, ``"M30"``, ``"M17"``...)."""
    return Block(state.location(), Motion.STOP, state.pos, state.pos, _modal_feed_mm_s(state), state.modal,
                 block_number=block_number, stop_code=code)


def event_block(state: ReaderState, block_number: int | None, code: str) -> Block:
    """An EVENT block at ``state.pos``: the machine function ``code`` ("M6", "M5", "M8", "M1" ...).

    Its time is the machine's (``[cycle]`` in the machine model), applied by the path stage.
    """
    return Block(state.location(), Motion.EVENT, state.pos, state.pos, _modal_feed_mm_s(state), state.modal,
                 block_number=block_number, stop_code=code)


def _modal_feed_mm_s(state: ReaderState) -> float:
    return (state.feed_mm_min or 0.0) * state.feed_scale / S_PER_MIN


def cycle_blocks(state: ReaderState, code: str, addr: Addresses, incremental: bool, length_scale: float,
                 offset: Vec3, feed_mm_min: float | None, feed_scale: float, modal: Modal) -> list[Block]:
    """A canned-cycle block: the moves of its hole(s) (see :mod:`controller.nc.canned`).

    R, Z, Q, P are sticky while cycle blocks follow each other; ``K`` (Fanuc)
    or ``L`` (LinuxCNC) repeats the hole.
    """
    old = state.cycle if state.motion in CYCLES and state.cycle is not None else None
    cycle = CycleState(old.initial_z if old else state.pos[2])
    if old:
        cycle.r, cycle.z, cycle.q, cycle.p_s = old.r, old.z, old.q, old.p_s
    for key in ("R", "Z", "Q"):
        if key in addr:
            setattr(cycle, key.lower(), addr[key].value * length_scale)
    if cycle.q is not None and cycle.q <= 0:
        raise BlockError(f"peck increment Q must be positive, not {addr['Q'].value:g}", addr.get("Q"))
    if "P" in addr:
        cycle.p_s = addr["P"].value / (MS_PER_S if state.dialect is Dialect.FANUC else 1.0)
    if cycle.r is None or cycle.z is None:
        raise BlockError(f"canned cycle {code} needs R (retract plane) and Z (hole bottom)", column=0, text=code)
    repeat_word = addr.get("K" if state.dialect is Dialect.FANUC else "L")
    repeats = 1 if repeat_word is None else int(repeat_word.value)
    if repeat_word is not None and (repeat_word.value != repeats or repeats < 0):
        raise BlockError("cycle repeat count must be a whole number ≥ 0", repeat_word)
    feed = path_feed_mm_s(state, feed_mm_min, feed_scale, "G1", addr)
    state.line_changes["cycle"] = cycle
    loc = state.location()

    def make(motion, start, end, dwell_s=0.0, code=""):
        return Block(loc, motion, start, end, feed, modal, dwell_s=dwell_s, stop_code=code)

    blocks: list[Block] = []
    pos = state.pos
    xy_words = (addr.get("X"), addr.get("Y"), None)
    retract_to_r = state.get("retract_to_r")
    for _ in range(repeats):
        x, y, _z = words_target_mm(pos, xy_words, length_scale, offset, incremental)
        hole = expand_hole(code, cycle, pos, [x, y], incremental, retract_to_r, offset[2], feed, make)
        blocks.extend(hole)
        pos = hole[-1].end_mm
    return blocks



def cycle84_blocks(state: ReaderState, w: Word, offset: Vec3, length_scale: float, modal: Modal) -> list[Block]:
    """Sinumerik ``CYCLE84(RTP, RFP, SDIS, DP, DPR, DIT, SDAC, MPIT, PIT, POSS, SST, SST1, ...)``: rigid
    tapping at the current position (see :func:`controller.nc.canned.cycle84_moves`); Z values
    absolute in the active frame, lengths in program units, speeds in rpm."""
    names = ("RTP", "RFP", "SDIS", "DP", "DPR", "DIT", "SDAC", "MPIT", "PIT", "POSS", "SST", "SST1")
    values: dict[str, float] = {}
    for name, text in zip(names, split_args(w.args)):
        if text.strip():
            values[name] = evaluate(text.translate(ASCII_UPPER), 0, False, state.lookup)[0]
    for name in ("RTP", "RFP"):
        if name not in values:
            raise BlockError(f"CYCLE84 needs {name}", w)
    if "DP" not in values and "DPR" not in values:
        raise BlockError("CYCLE84 needs the thread depth DP (absolute) or DPR (from RFP)", w)
    if values.get("PIT"):
        pitch = abs(values["PIT"]) * length_scale
    elif abs(values.get("MPIT", 0.0)) in ISO_COARSE_PITCH_MM:
        pitch = ISO_COARSE_PITCH_MM[int(abs(values["MPIT"]))]
    else:
        raise BlockError("CYCLE84 needs the pitch PIT or a thread size MPIT of M3 … M48", w)
    rpm = abs(values.get("SST", 0.0)) or state.spindle_rpm
    if rpm <= 0:
        raise BlockError("CYCLE84 needs the tapping speed SST (or a spindle speed S)", w)
    rpm_out = abs(values.get("SST1", 0.0)) or rpm
    z0 = offset[2]
    rfp = values["RFP"] * length_scale + z0
    clearance = rfp + abs(values.get("SDIS", 0.0)) * length_scale
    bottom = values["DP"] * length_scale + z0 if "DP" in values else rfp - abs(values["DPR"]) * length_scale
    loc = state.location()

    def make(motion, start, end, dwell_s=0.0, code="", feed=None):
        return Block(loc, motion, start, end, _modal_feed_mm_s(state) if feed is None else feed, modal,
                     dwell_s=dwell_s, stop_code=code)

    return cycle84_moves(state.pos, values["RTP"] * length_scale + z0, clearance, bottom,
                         max(values.get("DIT", 0.0), 0.0), rpm * pitch / S_PER_MIN, rpm_out * pitch / S_PER_MIN,
                         make)
