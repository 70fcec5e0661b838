"""Blocks -> :class:`~controller.path.path.Path`: grouping, geometry, layout along s, joints, events.

1. Group the blocks: one group per line, arc, zero-length motion block, dwell
   or stop, and one per spline curve (consecutive SPLINE blocks of one kind
   until a block with ``starts_curve``).  Any other block ends a spline curve.
2. Build the geometry: lines, arcs and approximating splines first; then
   CSPLINE/ASPLINE, whose TAN boundary conditions need the neighbours'
   tangents (a neighbouring CSPLINE/ASPLINE not yet built lends its first
   chord).  Neighbours are the adjacent moving groups, skipping zero-length
   blocks; a dwell or stop in between means "no neighbour".
3. Split spline curves at inner tangent discontinuities (multiple knots,
   G5 chains with broken tangents), so every corner of the path is a joint.
4. Round the corners between G1 lines in G641/G642/G645 (:mod:`controller.path.blend`):
   the lines are trimmed and the blend becomes the last element of the block
   ending at the corner.  With dog-leg rapids (``PathSettings.axis_rapid_mm_s``) a G0
   becomes the legs of :mod:`controller.path.rapids`, one line element each.
5. Lay the elements end to end along s; record where each block begins and
   ends, the events, and the joints (vectorised).

The blocks are read as columns first (:class:`_Blocks`: kind, line length, G0/G1, exact
stops, one pass over the blocks each), so lines and zero-length blocks cost no Python code
per block: only arcs, spline curves, corner blends and events are handled one by one.
A line's length is ``math.dist(start, end)`` (mm); s (mm) is the running sum of the
element lengths in path order.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from itertools import chain, compress
from operator import attrgetter

import numpy as np

from controller.errors import NcProgramError
from controller.nc.blocks import Block, Motion, PathMode, SplineKind
from controller.path.blend import (
    BLEND_KIND_CODE, ROUNDING_MODES, BlendSegment, blend_segments, plan_blend, spanning_blends,
)
from controller.path.bsplines import (
    SplineBuild, build_bezier, build_bspline, build_nurbs_fanuc, build_nurbs_linuxcnc,
)
from controller.path.compressor import compress_runs, compressor_active
from controller.path.piecewise import PiecewiseCurve
from controller.path.rapids import dog_leg_points
from controller.path.elements import ARC, CURVE, LINE, CurveSegment, Geometry
from controller.path.events import PROGRAM_START_LINE, EventTimes, spindle_waits
from controller.path.frenet import freeze
from controller.path.interpolating import build_interpolating
from controller.path.lines_arcs import ArcFamily, LineFamily, resolve_arc
from controller.path.path import KIND_NAMES, ElementTable, JointTable, Path, PathEvent
from controller.path.settings import ZERO_LENGTH_MM, PathSettings, resolve_settings
from controller.perf import paused_gc

#: Event kinds that are blocks of their own (a joint has the event when its block lies between the sides).
_BLOCK_EVENTS = frozenset({"dwell", "stop", "program_end", "machine"})
_SPLINE_CODE = {SplineKind.BSPLINE: 2, SplineKind.CSPLINE: 3, SplineKind.ASPLINE: 4,
                SplineKind.CUBIC_BEZIER: 5, SplineKind.QUADRATIC_BSPLINE: 6, SplineKind.NURBS: 7}
_INTERPOLATING = (SplineKind.CSPLINE, SplineKind.ASPLINE)
_COMPRESSED_CODE = KIND_NAMES.index("compressed")


class _Group:
    """Blocks first..last and the pieces (future elements) they make."""

    __slots__ = ("kind", "first", "last", "pieces", "block_local_s", "end_local_s")

    def __init__(self, kind: str, first: int, last: int):
        self.kind, self.first, self.last = kind, first, last
        self.pieces: list = []  # (family, geometry, length_mm, kind_code, first_block, last_block)
        self.block_local_s = None  # spline groups: begin s of each block from the group start


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else None


def split_params(curve: PiecewiseCurve, tol_rad: float) -> list[tuple[float, float]]:
    """Parameter ranges of ``curve`` between the corners where its tangent turns by > tol.

    Corners can only be at breakpoints (multiple knots) or at cusps (zero speed).
    """
    x = curve.breaks_and_dips()
    if len(x) <= 2:
        return [(x[0], x[-1])]
    inner = x[1:-1]
    nudge = 1e-7 * np.minimum(inner - x[:-2], x[2:] - inner)
    sides = []
    for left in (True, False):
        u = np.nextafter(inner, -np.inf) if left else inner.copy()
        d = curve.derivatives(u, 1)[1]
        stalled = np.linalg.norm(d, axis=1) <= 1e-12 * (1.0 + np.abs(d).max())
        if stalled.any():
            shift = -nudge[stalled] if left else nudge[stalled]
            d[stalled] = curve.derivatives(inner[stalled] + shift, 1)[1]
        sides.append(d)
    cross = np.linalg.norm(np.cross(sides[0], sides[1]), axis=1)
    angle = np.arctan2(cross, np.einsum("ij,ij->i", sides[0], sides[1]))
    cuts = np.concatenate([[x[0]], inner[angle > tol_rad], [x[-1]]])
    return list(zip(cuts[:-1], cuts[1:]))


def _spline_pieces(group: _Group, build: SplineBuild, settings: PathSettings, kind_code: int) -> None:
    """Split the curve into CurveSegments and place the group's blocks on them."""
    ranges = split_params(build.curve, settings.tangent_tolerance_rad)
    segments = [CurveSegment(build.curve, a, b) for a, b in ranges]
    segments = [seg for seg in segments if seg.length_mm > ZERO_LENGTH_MM] or segments[:1]
    u_starts = np.array([seg.u_a for seg in segments])
    offsets = np.concatenate([[0.0], np.cumsum([seg.length_mm for seg in segments])])
    bu = np.clip(build.block_u, segments[0].u_a, segments[-1].u_b)
    which = np.clip(np.searchsorted(u_starts, bu, side="right") - 1, 0, len(segments) - 1)
    local = np.empty(len(bu))
    for k, seg in enumerate(segments):
        sel = which == k
        if sel.any():
            local[sel] = offsets[k] + seg.table.s_of_u(bu[sel])
    group.block_local_s = np.maximum.accumulate(local)
    group.end_local_s = offsets[-1]
    for seg in segments:
        first = group.first + int(np.searchsorted(bu, seg.u_a, side="right") - 1)
        last = group.first + max(int(np.searchsorted(bu, seg.u_b, side="left") - 1), 0)
        group.pieces.append((CURVE, seg, seg.length_mm, kind_code, max(first, group.first), last))


def _start_tangent(group: _Group, blocks) -> np.ndarray | None:
    if group.kind == "spline" and not group.pieces:  # interpolating spline not built yet: first chord
        start = np.asarray(blocks[group.first].start_mm, float)
        for b in blocks[group.first : group.last + 1]:
            chord = np.asarray(b.end_mm, float) - start
            length = float(np.linalg.norm(chord))
            if length > ZERO_LENGTH_MM:
                return chord / length
        return None
    return _piece_tangent(group.pieces[0], at_end=False)


def _piece_tangent(piece, at_end: bool) -> np.ndarray:
    family, geom, length = piece[0], piece[1], piece[2]
    s = np.array([length if at_end else 0.0])
    if family == LINE:
        return _unit(np.asarray(geom[1], float) - np.asarray(geom[0], float))
    if family == ARC:
        return ArcFamily([geom]).evaluate(np.zeros(1, np.intp), s, 1)[1][0]
    return geom.evaluate(s, 1)[1][0]


# --- the blocks as columns -------------------------------------------------------------

# What each block makes (_Blocks.kind): a group of its own, except consecutive SPLINE blocks
# of one curve, which make one group.
_ZERO, _LINE, _ARC, _EVENT, _SPLINE = range(5)

_motion_of, _start_of, _end_of = attrgetter("motion"), attrgetter("start_mm"), attrgetter("end_mm")
_path_mode_of, _exact_stop_of = attrgetter("modal.path_mode"), attrgetter("exact_stop")
_line_of, _feed_of, _length_of = attrgetter("loc.line"), attrgetter("feed_mm_s"), attrgetter("length_mm")


def _identities(objects, n: int) -> np.ndarray:
    """``id`` of each object, (n,): ``x is Motion.RAPID`` for every block becomes one array compare."""
    return np.fromiter(map(id, objects), np.uintp, n)


class _Blocks:
    """The per-block columns the builder works on, each read in one pass (no Python code per block).

    kind : (B,) int8
        _ZERO (a G0/G1 that moves at most ZERO_LENGTH_MM, or a machine function that takes no
        time), _LINE, _ARC, _SPLINE, _EVENT (dwell, stop, a machine function with a time).
    holds : dict
        Per _EVENT block: (event kind, hold s, category), see :mod:`controller.path.events`.
    spindle_stops : list of the M5 blocks' indices.
    length : (B,) float
        ``math.dist(start_mm, end_mm)`` of the G0/G1 blocks (a line's length), 0 elsewhere.
    rapid, linear, stops : (B,) bool
        G0, G1, and the exact stop at the block end (G9, G60/G61).
    path_mode : (B,) ids of the blocks' ``modal.path_mode``.
    starts, ends : lists of the blocks' ``start_mm`` and ``end_mm``.
    arc_blocks : list of the arc blocks' indices.
    """

    def __init__(self, blocks, times: EventTimes = EventTimes()):
        n = self.n = len(blocks)
        motion = _identities(map(_motion_of, blocks), n)
        self.rapid, self.linear = motion == id(Motion.RAPID), motion == id(Motion.LINEAR)
        straight = self.rapid | self.linear
        self.starts, self.ends = list(map(_start_of, blocks)), list(map(_end_of, blocks))
        flags = straight.tolist()
        dist = np.fromiter(map(math.dist, compress(self.starts, flags), compress(self.ends, flags)), float,
                           int(np.count_nonzero(straight)))
        self.length = np.zeros(n)
        self.length[straight] = dist
        kind = np.full(n, _EVENT, np.int8)
        kind[straight] = np.where(dist > ZERO_LENGTH_MM, _LINE, _ZERO)
        kind[(motion == id(Motion.ARC_CW)) | (motion == id(Motion.ARC_CCW))] = _ARC
        kind[motion == id(Motion.SPLINE)] = _SPLINE
        self.holds, self.spindle_stops = {}, []
        for i in np.flatnonzero(kind == _EVENT).tolist():
            hold = times.block_hold(blocks[i])
            if hold is None:
                kind[i] = _ZERO  # a machine function that takes no time: not even a stop
            else:
                self.holds[i] = hold
            if blocks[i].motion is Motion.EVENT and blocks[i].stop_code.upper() in ("M5", "M05"):
                self.spindle_stops.append(i)
        self.kind = kind
        self.arc_blocks = np.flatnonzero(kind == _ARC).tolist()
        self.path_mode = _identities(map(_path_mode_of, blocks), n)
        self.stops = np.fromiter(map(_exact_stop_of, blocks), bool, n)
        self.stops |= self.path_mode == id(PathMode.EXACT_STOP)


def _build_spline(group: _Group, blocks, settings: PathSettings) -> None:
    """Build a BSPLINE, NURBS or G5/G5.1 curve (CSPLINE/ASPLINE wait for their neighbours)."""
    b = blocks[group.first]
    blks = list(blocks[group.first : group.last + 1])
    kind = b.spline.kind
    if kind is SplineKind.BSPLINE:
        build = build_bspline(blks, settings)
    elif kind is SplineKind.NURBS:
        build = build_nurbs_linuxcnc(blks) if b.spline.knot is None else build_nurbs_fanuc(blks, settings)
    else:
        build = build_bezier(blks)
    _spline_pieces(group, build, settings, _SPLINE_CODE[kind])


def _neighbour(cols: _Blocks, arcs: list, spline_at: dict, k: int, step: int) -> _Group | None:
    """The moving group from block ``k`` on in direction ``step``, skipping zero-length blocks.

    None at the program's ends and at a dwell or stop.  ``spline_at``: the spline groups
    by their first and last block.
    """
    kind = cols.kind
    while 0 <= k < cols.n and kind[k] == _ZERO:
        k += step
    if not 0 <= k < cols.n or kind[k] == _EVENT:
        return None
    if kind[k] == _SPLINE:
        return spline_at[k]
    if kind[k] == _LINE:
        group = _Group("line", k, k)
        group.pieces.append((LINE, (cols.starts[k], cols.ends[k]), float(cols.length[k]), 0, k, k))
    else:
        group = _Group("arc", k, k)
        arc = arcs[bisect_left(cols.arc_blocks, k)]
        group.pieces.append((ARC, arc, arc.length_mm, 1, k, k))
    return group


def build_path(blocks, settings=None) -> Path:
    """Build the arc-length parameterised path of a program.

    Parameters
    ----------
    blocks : sequence of Block
        Fully resolved blocks (``NcProgram.blocks``).
    settings : PathSettings or MachineModel, optional
        Geometry settings (a machine model is converted with
        :meth:`PathSettings.from_machine`); defaults to ``PathSettings()``.

    Returns
    -------
    Path

    Raises
    ------
    NcProgramError
        A geometric problem, naming the NC line: arc radius mismatch, radius too
        small, zero-length spline curve, bad NURBS knots or weights.
    """
    settings = resolve_settings(settings)
    blocks = tuple(blocks)
    with paused_gc():  # one small object per block: see controller.perf
        return _build(blocks, settings)


def _build(blocks: tuple[Block, ...], settings: PathSettings) -> Path:
    cols = _Blocks(blocks, settings.events)
    splines = _spline_groups(blocks, cols)
    arcs = _build_arcs_and_splines(blocks, cols, splines, settings)
    if compressor_active(blocks):  # COMPON/COMPCURV/COMPCAD runs become curves, placed like splines
        splines = sorted(splines + _compressed(blocks, cols, settings), key=attrgetter("first"))
    spline_at = {}
    for group in splines:
        spline_at[group.first] = spline_at[group.last] = group
    for group in splines:
        if group.kind == "spline" and blocks[group.first].spline.kind in _INTERPOLATING:
            before = _neighbour(cols, arcs, spline_at, group.first - 1, -1)
            after = _neighbour(cols, arcs, spline_at, group.last + 1, +1)
            t_in = _piece_tangent(before.pieces[-1], at_end=True) if before else None
            t_out = _start_tangent(after, blocks) if after else None
            build = build_interpolating(list(blocks[group.first : group.last + 1]), settings, t_in, t_out)
            _spline_pieces(group, build, settings, _SPLINE_CODE[blocks[group.first].spline.kind])
    trimmed = _round_corners(blocks, cols, settings) if settings.rounding else {}
    if settings.axis_rapid_mm_s is not None:
        trimmed.update(_dog_legs(cols, settings.axis_rapid_mm_s))
    return _layout(blocks, cols, splines, arcs, trimmed, settings)


def _compressed(blocks, cols: _Blocks, settings: PathSettings) -> list[_Group]:
    """The G1 runs the compressor replaces by a curve (:mod:`controller.path.compressor`); their
    blocks become spline blocks of the columns (no G642 blend inside a run)."""
    eligible = cols.linear & ((cols.kind == _LINE) | (cols.kind == _ZERO)) & ~cols.stops
    groups = []
    for run in compress_runs(blocks, eligible, cols.length, settings.compressor):
        group = _Group("compressed", run.first, run.last)
        _spline_pieces(group, run.build, settings, _COMPRESSED_CODE)
        cols.kind[run.first : run.last + 1] = _SPLINE
        groups.append(group)
    return groups


def _dog_legs(cols: _Blocks, rates_mm_s) -> dict[int, list]:
    """The G0 blocks whose dog-leg polyline (:func:`controller.path.rapids.dog_leg_points`) has
    more than one leg: block -> its legs as line pieces."""
    pieces = {}
    for k in np.flatnonzero(cols.rapid & (cols.kind == _LINE)).tolist():
        points = dog_leg_points(cols.starts[k], cols.ends[k], rates_mm_s)
        if len(points) > 2:
            pieces[k] = [(LINE, (a, b), math.dist(a, b), 0, k, k) for a, b in zip(points[:-1], points[1:])]
    return pieces


def _spline_groups(blocks, cols: _Blocks) -> list[_Group]:
    """The spline curves: consecutive SPLINE blocks of one kind, until a block with ``starts_curve``."""
    groups, n, taken = [], cols.n, 0
    for i in np.flatnonzero(cols.kind == _SPLINE).tolist():
        if i < taken:
            continue
        b = blocks[i]
        if b.spline is None:
            raise NcProgramError("spline block without spline data", b.loc)
        j = i + 1
        while (j < n and blocks[j].motion is Motion.SPLINE and blocks[j].spline is not None
               and blocks[j].spline.kind is b.spline.kind and not blocks[j].spline.starts_curve):
            j += 1
        groups.append(_Group("spline", i, j - 1))
        taken = j
    return groups


def _build_arcs_and_splines(blocks, cols: _Blocks, splines: list[_Group], settings: PathSettings) -> list:
    """Resolve the arcs (returned in block order) and build the BSPLINE/NURBS/G5 curves.

    In block order, so the first bad block of the program is the one reported.
    """
    tol, arc_blocks = settings.arc_radius_tolerance_mm, cols.arc_blocks
    arcs, done = [], 0
    for group in splines:
        upto = bisect_left(arc_blocks, group.first)
        arcs += [resolve_arc(blocks[i], tol) for i in arc_blocks[done:upto]]
        done = upto
        if blocks[group.first].spline.kind not in _INTERPOLATING:
            _build_spline(group, blocks, settings)
    arcs += [resolve_arc(blocks[i], tol) for i in arc_blocks[done:]]
    return arcs


def _round_corners(blocks, cols: _Blocks, settings: PathSettings) -> dict[int, list]:
    """The rounded line–line corners: per line block that is trimmed, its new pieces.

    A corner is between two lines with only zero-length blocks between them; the line
    in keeps what is left of it and gets the blend as its last piece.
    """
    kind = cols.kind
    moving = np.flatnonzero(kind != _ZERO)
    into, out = moving[:-1], moving[1:]
    # plan_blend rounds only G1–G1 corners whose first block is in a rounding mode: ask it about those
    rounding = np.isin(cols.path_mode[into], np.array([id(mode) for mode in ROUNDING_MODES], np.uintp))
    maybe = (kind[into] == _LINE) & (kind[out] == _LINE) & cols.linear[into] & cols.linear[out] & rounding
    corners = []  # (line in, line out, CornerBlend)
    for i, j in zip(into[maybe].tolist(), out[maybe].tolist()):
        blend = plan_blend(blocks, i, j, settings)
        if blend is not None:
            corners.append((i, j, blend))
    if not corners:
        return {}
    trims: dict[int, list] = {}  # block -> [cut at the start, cut at the end, blend segment, leading segment]
    spans = spanning_blends(blocks, corners, settings)  # chains of short blocks: one curve each
    for span in spans:
        first, *inner, last = span.blocks
        trims.setdefault(first, [0.0, 0.0, None, None])[1:3] = [span.cut_in_mm, span.segments[0]]
        for k, seg in zip(inner, span.segments[1:-1]):
            trims[k] = [float(cols.length[k]), 0.0, None, seg]
        trims.setdefault(last, [0.0, 0.0, None, None])[0::3] = [span.cut_out_mm, span.segments[-1]]
    spanned = {c for span in spans for c in span.corners}
    corners = [c for n, c in enumerate(corners) if n not in spanned]
    for (i, j, blend), seg in zip(corners, blend_segments([c[2] for c in corners])):
        trims.setdefault(i, [0.0, 0.0, None, None])[1:3] = [blend.trim_mm, seg]
        trims.setdefault(j, [0.0, 0.0, None, None])[0] = blend.trim_mm
    pieces = {}
    for k, (cut_start, cut_end, seg, lead) in trims.items():
        length = float(cols.length[k])
        start, end = np.asarray(cols.starts[k], float), np.asarray(cols.ends[k], float)
        m = (end - start) / length
        pieces[k] = [] if lead is None else [(CURVE, lead, lead.length_mm, BLEND_KIND_CODE, k, k)]
        if length - cut_start - cut_end > ZERO_LENGTH_MM:
            pieces[k].append((LINE, (tuple(start + cut_start * m), tuple(end - cut_end * m)),
                              length - cut_start - cut_end, 0, k, k))
        if seg is not None:
            pieces[k].append((CURVE, seg, seg.length_mm, BLEND_KIND_CODE, k, k))
    return pieces


def _event(cols: _Blocks, blocks, index: int, s: float) -> PathEvent:
    kind, hold_s, category = cols.holds[index]
    block = blocks[index]
    return PathEvent(kind, s, index, block.line, dwell_s=hold_s, code=block.stop_code, category=category)


def _cycle_events(blocks, cols: _Blocks, events: list, block_s: np.ndarray, length_mm: float,
                  times: EventTimes) -> list[PathEvent]:
    """The events that are not blocks of their own: the spindle waits at the start of moves,
    the program start, and the program end of a program without M2/M30."""
    kind = cols.kind
    feed_move = ((kind == _LINE) & cols.linear) | (kind == _ARC) | (kind == _SPLINE)
    rapid_move = (kind == _LINE) & cols.rapid
    stops = np.zeros(cols.n, bool)
    stops[cols.spindle_stops] = True
    out = [PathEvent("spindle", float(block_s[i]), i, blocks[i].line, dwell_s=wait_s, code=f"S{abs(rpm):g}",
                     category="spindle")
           for i, wait_s, rpm in spindle_waits(blocks, feed_move, stops, times, rapid_move)]
    if cols.n and times.program_start_s > 0:
        out.append(PathEvent("program_start", 0.0, 0, PROGRAM_START_LINE, dwell_s=times.program_start_s,
                             category="other"))
    if cols.n and times.program_end_s > 0 and not any(ev.kind == "program_end" for ev in events):
        out.append(PathEvent("program_end", length_mm, cols.n - 1, blocks[-1].line,
                             dwell_s=times.program_end_s, category="other"))
    return out


def _layout(blocks, cols: _Blocks, splines: list[_Group], arcs: list, trimmed: dict[int, list],
            settings: PathSettings) -> Path:
    """Lay the elements end to end along s, in block order.

    A line or arc block is one element unless it has pieces of its own (a trimmed line:
    ``trimmed``; a spline curve: its group's pieces, at its first block); those are filled
    in one by one, the rest as columns.  s is the running sum of the lengths, in element
    order.
    """
    n, kind = cols.n, cols.kind
    own = {group.first: group.pieces for group in splines}  # block -> its pieces
    own.update(trimmed)
    own_blocks = sorted(own)
    single = (kind == _LINE) | (kind == _ARC)
    counts = single.astype(np.intp)
    if own_blocks:
        single[own_blocks] = False
        counts[own_blocks] = [len(own[i]) for i in own_blocks]
    end = np.cumsum(counts)
    begin = end - counts  # each block's first element
    n_elements = int(end[-1]) if n else 0
    family, kind_code = np.zeros(n_elements, np.int8), np.zeros(n_elements, np.int8)  # LINE, "line"
    first, length = np.empty(n_elements, np.intp), np.empty(n_elements)
    at = begin[single]
    first[at] = np.flatnonzero(single)
    length[at] = cols.length[single]
    arc_at = begin[cols.arc_blocks]
    family[arc_at], kind_code[arc_at] = ARC, 1
    length[arc_at] = np.fromiter(map(_length_of, arcs), float, len(arcs))
    last = first.copy()
    line_geometry, curves, blends = {}, [], []  # blends: (element, group's first element, block)
    for i in own_blocks:
        o = int(begin[i])
        for e, (fam, geom, piece_length, code, first_block, last_block) in enumerate(own[i], o):
            family[e], kind_code[e], length[e] = fam, code, piece_length
            first[e], last[e] = first_block, last_block
            if fam == LINE:
                line_geometry[e] = geom
            else:  # own pieces are lines and curves only
                curves.append(geom)
                if isinstance(geom, BlendSegment):
                    blends.append((e, o, first_block))
    s_at = np.zeros(n_elements + 1)  # s at the start of each element, and the path end
    np.cumsum(length, out=s_at[1:])
    block_s, block_end = s_at[begin], s_at[end]
    events = [_event(cols, blocks, i, float(s_at[begin[i]])) for i in np.flatnonzero(kind == _EVENT).tolist()]
    for group in splines:
        o = int(begin[group.first])
        s0, s = s_at[o], s_at[o + len(group.pieces)]
        local = group.block_local_s
        block_s[group.first : group.last + 1] = s0 + local
        block_end[group.first : group.last + 1] = s0 + np.append(local[1:], group.end_local_s)
        piece_starts = s_at[o : o + len(group.pieces)]
        for j in range(group.first, group.last + 1):
            inside = block_end[j] < s - 1e-12 and not np.any(np.abs(piece_starts - block_end[j]) <= 1e-12)
            if inside and cols.stops[j]:
                events.append(PathEvent("exact_stop", float(block_end[j]), j, blocks[j].line))
    events.extend(_cycle_events(blocks, cols, events, block_s, float(s_at[-1]), settings.events))
    events.sort(key=lambda ev: (ev.s_mm, ev.block_index))
    member = np.empty(n_elements, np.intp)
    for fam in (LINE, ARC, CURVE):
        sel = family == fam
        member[sel] = np.arange(np.count_nonzero(sel))
    line_blocks = first[family == LINE]
    lines = _line_family(cols, line_blocks, {int(member[e]): geom for e, geom in line_geometry.items()})
    geometry = Geometry(family, member, s_at[:-1].copy(), length, lines, ArcFamily(arcs), curves)
    rapid = cols.rapid[first]
    table = ElementTable(kind_code, geometry.s_start_mm, geometry.length_mm, first, last, rapid)
    freeze(table.kind_code, table.first_block, table.last_block, rapid, block_s, block_end)
    owners = np.flatnonzero(block_end > block_s)
    owner_s = block_s[owners]
    blend_starts = [(s_at[e], b) for e, o, b in blends if s_at[e] > s_at[o]]  # not at its block's start
    if blend_starts:  # a blend begins a second owned piece of its block: Path.sample_s samples it
        extra_s, extra_block = (np.array(x) for x in zip(*blend_starts))
        order = np.argsort(np.concatenate([owner_s, extra_s]), kind="stable")
        owner_s = np.concatenate([owner_s, extra_s])[order]
        owners = np.concatenate([owners, extra_block.astype(np.intp)])[order]
    start = np.asarray(blocks[0].start_mm if blocks else (0.0, 0.0, 0.0), float)
    if geometry.n_elements:
        start = geometry.evaluate(np.zeros(1, np.intp), np.zeros(1), 0)[0][0]
    arrays = [np.fromiter(map(_line_of, blocks), np.intp, n), np.fromiter(map(_feed_of, blocks), float, n),
              owner_s, owners]
    freeze(*arrays, start)
    return Path(blocks, settings, float(s_at[-1]), start, block_s, block_end, table,
                _joints(cols.stops, geometry, table, events, settings), tuple(events), geometry, *arrays)


def _line_family(cols: _Blocks, line_blocks: np.ndarray, trimmed: dict[int, tuple]) -> LineFamily:
    """The lines of the path (blocks ``line_blocks``, in path order) from their blocks' points,
    except the trimmed ones: line -> (start, end)."""
    every = cols.kind == _LINE
    flags, m = every.tolist(), int(np.count_nonzero(every))
    starts = np.fromiter(chain.from_iterable(compress(cols.starts, flags)), float, 3 * m).reshape(m, 3)
    ends = np.fromiter(chain.from_iterable(compress(cols.ends, flags)), float, 3 * m).reshape(m, 3)
    if len(line_blocks) != m:
        rows = np.searchsorted(np.flatnonzero(every), line_blocks)
        starts, ends = starts[rows], ends[rows]
    for r, (a, b) in trimmed.items():
        starts[r], ends[r] = a, b
    return LineFamily(starts, ends)


def _joints(stop_flags: np.ndarray, geometry: Geometry, table: ElementTable, events, settings) -> JointTable:
    """The joints between consecutive elements (``stop_flags``: the blocks with an exact stop)."""
    n = geometry.n_elements - 1
    if n <= 0:
        empty3, empty = np.zeros((0, 3)), np.zeros(0)
        return JointTable(empty, empty3, empty3, empty3, empty3, empty, empty.astype(np.intp),
                          *(empty.astype(bool) for _ in range(4)))
    left, right = np.arange(n), np.arange(1, n + 1)
    _, t_in, k_in = geometry.evaluate(left, geometry.length_mm[left], 2)
    _, t_out, k_out = geometry.evaluate(right, np.zeros(n), 2)
    cross = np.linalg.norm(np.cross(t_in, t_out), axis=1)
    angle = np.arctan2(cross, np.einsum("ij,ij->i", t_in, t_out))
    first_after, last_before = table.first_block[right], table.last_block[left]
    cum_stop = np.concatenate([[0], np.cumsum(stop_flags)])
    exact = cum_stop[np.maximum(first_after, last_before)] - cum_stop[last_before] > 0
    # an event block between the two sides (a dwell, stop or machine function) ...
    event_blocks = np.array(sorted(ev.block_index for ev in events if ev.kind in _BLOCK_EVENTS), np.intp)
    has_event = (np.searchsorted(event_blocks, first_after) - np.searchsorted(event_blocks, last_before)) > 0
    s = geometry.s_start_mm[right]
    waits = [ev.s_mm for ev in events if ev.kind == "spindle"]
    if waits:  # ... or a spindle wait at the start of the block after the joint
        has_event |= np.isin(s, np.array(waits))
    out = JointTable(s, t_in, t_out, k_in, k_out, angle, first_after,
                     angle < settings.tangent_tolerance_rad, exact,
                     table.rapid[left] != table.rapid[right], has_event)
    freeze(*(getattr(out, f) for f in out.__dataclass_fields__))
    return out
