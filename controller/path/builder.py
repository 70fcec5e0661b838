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
   ending at the corner.
5. Lay the elements end to end along s; record where each block begins and
   ends, the events, and the joints (vectorised).
"""

from __future__ import annotations

import math

import numpy as np

from controller.errors import NcProgramError
from controller.nc.blocks import Block, Motion, PathMode, SplineKind
from controller.path.blend import (
    BLEND_KIND_CODE, ROUNDING_MODES, BlendSegment, blend_segments, plan_blend,
)
from controller.path.bsplines import (
    SplineBuild, build_bezier, build_bspline, build_nurbs_fanuc, build_nurbs_linuxcnc,
)
from controller.path.curves import PiecewiseCurve
from controller.path.elements import ARC, CURVE, LINE, CurveSegment, Geometry
from controller.path.frenet import freeze
from controller.path.interpolating import build_interpolating
from controller.path.lines_arcs import ArcFamily, LineFamily, resolve_arc
from controller.path.path import ElementTable, JointTable, Path, PathEvent
from controller.path.settings import ZERO_LENGTH_MM, PathSettings, resolve_settings
from controller.perf import paused_gc

_SPLINE_CODE = {SplineKind.BSPLINE: 2, SplineKind.CSPLINE: 3, SplineKind.ASPLINE: 4,
                SplineKind.CUBIC_BEZIER: 5, SplineKind.QUADRATIC_BSPLINE: 6, SplineKind.NURBS: 7}
_INTERPOLATING = (SplineKind.CSPLINE, SplineKind.ASPLINE)


class _Group:
    """Blocks first..last and the pieces (future elements) they make."""

    __slots__ = ("kind", "first", "last", "pieces", "block_local_s", "end_local_s")

    def __init__(self, kind: str, first: int, last: int):
        self.kind, self.first, self.last = kind, first, last
        self.pieces: list = []  # (family, geometry, length_mm, kind_code, first_block, last_block)
        self.block_local_s = None  # spline groups: begin s of each block from the group start


def _group_blocks(blocks: tuple[Block, ...]) -> list[_Group]:
    groups, i, n = [], 0, len(blocks)
    while i < n:
        b = blocks[i]
        if b.motion is Motion.SPLINE:
            if b.spline is None:
                raise NcProgramError("spline block without spline data", b.loc)
            j = i + 1
            while (j < n and blocks[j].motion is Motion.SPLINE and blocks[j].spline is not None
                   and blocks[j].spline.kind is b.spline.kind and not blocks[j].spline.starts_curve):
                j += 1
            groups.append(_Group("spline", i, j - 1))
            i = j
            continue
        if b.motion in (Motion.RAPID, Motion.LINEAR):
            moved = math.dist(b.start_mm, b.end_mm) > ZERO_LENGTH_MM
            groups.append(_Group("line" if moved else "zero", i, i))
        elif b.motion in (Motion.ARC_CW, Motion.ARC_CCW):
            groups.append(_Group("arc", i, i))
        else:
            groups.append(_Group("event", i, i))
        i += 1
    return groups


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
            t = _unit(np.asarray(b.end_mm, float) - start)
            if t is not None and np.linalg.norm(np.asarray(b.end_mm) - start) > ZERO_LENGTH_MM:
                return t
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


def _neighbour(groups: list[_Group], g: int, step: int) -> _Group | None:
    k = g + step
    while 0 <= k < len(groups) and groups[k].kind == "zero":
        k += step
    if not 0 <= k < len(groups) or groups[k].kind == "event":
        return None
    return groups[k]


def _build_group(group: _Group, blocks, settings: PathSettings) -> None:
    b = blocks[group.first]
    if group.kind == "line":
        group.pieces.append((LINE, (b.start_mm, b.end_mm), math.dist(b.start_mm, b.end_mm), 0,
                             group.first, group.first))
    elif group.kind == "arc":
        arc = resolve_arc(b, settings.arc_radius_tolerance_mm)
        group.pieces.append((ARC, arc, arc.length_mm, 1, group.first, group.first))
    elif group.kind == "spline" and b.spline.kind not in _INTERPOLATING:
        blks = list(blocks[group.first : group.last + 1])
        kind = b.spline.kind
        if kind is SplineKind.BSPLINE:
            build = build_bspline(blks, settings)
        elif kind is SplineKind.NURBS:
            build = build_nurbs_linuxcnc(blks) if b.spline.knot is None else build_nurbs_fanuc(blks, settings)
        else:
            build = build_bezier(blks)
        _spline_pieces(group, build, settings, _SPLINE_CODE[kind])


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
    groups = _group_blocks(blocks)
    for group in groups:
        _build_group(group, blocks, settings)
    for g, group in enumerate(groups):
        if group.kind == "spline" and blocks[group.first].spline.kind in _INTERPOLATING:
            before, after = _neighbour(groups, g, -1), _neighbour(groups, g, +1)
            t_in = _piece_tangent(before.pieces[-1], at_end=True) if before else None
            t_out = _start_tangent(after, blocks) if after else None
            build = build_interpolating(list(blocks[group.first : group.last + 1]), settings, t_in, t_out)
            _spline_pieces(group, build, settings, _SPLINE_CODE[blocks[group.first].spline.kind])
    if settings.rounding:
        _round_corners(blocks, groups, settings)
    return _layout(blocks, groups, settings)


def _round_corners(blocks, groups: list[_Group], settings: PathSettings) -> None:
    """Replace rounded line–line corners by blends: trim both lines, append the blend to the first."""
    corners = []  # (group of the line in, group of the line out, CornerBlend)
    previous = None  # the last line group, if only zero-length groups follow it
    for g, group in enumerate(groups):
        if group.kind == "zero":
            continue
        if group.kind == "line" and previous is not None:
            first = groups[previous].first
            if blocks[first].modal.path_mode in ROUNDING_MODES:
                blend = plan_blend(blocks, first, group.first, settings)
                if blend is not None:
                    corners.append((previous, g, blend))
        previous = g if group.kind == "line" else None
    if not corners:
        return
    trims: dict[int, list] = {}  # group -> [cut at the start, cut at the end, blend segment]
    for (g_in, g_out, blend), seg in zip(corners, blend_segments([c[2] for c in corners])):
        trims.setdefault(g_in, [0.0, 0.0, None])[1:] = [blend.trim_mm, seg]
        trims.setdefault(g_out, [0.0, 0.0, None])[0] = blend.trim_mm
    for g, (cut_start, cut_end, seg) in trims.items():
        group = groups[g]
        _, (start, end), length, kind_code, first, last = group.pieces[0]
        a, b = np.asarray(start, float), np.asarray(end, float)
        m = (b - a) / length
        group.pieces = []
        if length - cut_start - cut_end > ZERO_LENGTH_MM:
            group.pieces.append((LINE, (tuple(a + cut_start * m), tuple(b - cut_end * m)),
                                 length - cut_start - cut_end, kind_code, first, last))
        if seg is not None:
            group.pieces.append((CURVE, seg, seg.length_mm, BLEND_KIND_CODE, first, last))


def _event(block: Block, index: int, s: float) -> PathEvent:
    if block.motion is Motion.DWELL:
        return PathEvent("dwell", s, index, block.line, dwell_s=block.dwell_s)
    code = block.stop_code.upper()
    kind = "program_end" if code in ("M2", "M02", "M30") else "stop"
    return PathEvent(kind, s, index, block.line, code=block.stop_code)


def _stops_here(block: Block) -> bool:
    return block.exact_stop or block.modal.path_mode is PathMode.EXACT_STOP


def _layout(blocks, groups: list[_Group], settings: PathSettings) -> Path:
    n_blocks = len(blocks)
    block_s, block_end = np.zeros(n_blocks), np.zeros(n_blocks)
    rows: list[tuple] = []  # per element: family, member, s_start, length, kind, first, last
    line_ends, arcs, curves, events = [], [], [], []
    blend_starts = []  # (s, block) where a corner blend begins inside its block
    s = 0.0
    for group in groups:
        if group.kind in ("zero", "event"):
            block_s[group.first] = block_end[group.first] = s
            if group.kind == "event":
                events.append(_event(blocks[group.first], group.first, s))
            continue
        s0 = s
        for family, geom, length, kind_code, first, last in group.pieces:
            if s > s0 and isinstance(geom, BlendSegment):
                blend_starts.append((s, first))
            store = line_ends if family == LINE else arcs if family == ARC else curves
            rows.append((family, len(store), s, length, kind_code, first, last))
            store.append(geom)
            s += length
        if group.kind == "spline":
            local = group.block_local_s
            block_s[group.first : group.last + 1] = s0 + local
            block_end[group.first : group.last + 1] = s0 + np.append(local[1:], group.end_local_s)
            piece_starts = np.array([r[2] for r in rows[-len(group.pieces):]])
            for j in range(group.first, group.last + 1):
                inside = block_end[j] < s - 1e-12 and not np.any(np.abs(piece_starts - block_end[j]) <= 1e-12)
                if inside and _stops_here(blocks[j]):
                    events.append(PathEvent("exact_stop", float(block_end[j]), j, blocks[j].line))
        else:
            block_s[group.first], block_end[group.first] = s0, s
    events.sort(key=lambda ev: (ev.s_mm, ev.block_index))
    names = ("family", "member", "s_start", "length", "kind", "first", "last")
    cols = dict(zip(names, zip(*rows))) if rows else {k: () for k in names}
    lines = LineFamily(np.array([p[0] for p in line_ends], float).reshape(-1, 3),
                       np.array([p[1] for p in line_ends], float).reshape(-1, 3))
    geometry = Geometry(cols["family"], cols["member"], cols["s_start"], cols["length"], lines,
                        ArcFamily(arcs), curves)
    rapid = np.array([blocks[f].motion is Motion.RAPID for f in cols["first"]], bool)
    table = ElementTable(np.array(cols["kind"], np.int8), geometry.s_start_mm, geometry.length_mm,
                         np.array(cols["first"], np.intp), np.array(cols["last"], np.intp), rapid)
    freeze(table.kind_code, table.first_block, table.last_block, rapid, block_s, block_end)
    owners = np.flatnonzero(block_end > block_s)
    owner_s = block_s[owners]
    if blend_starts:  # a blend begins a second owned piece of its block: Path.sample_s samples it
        extra_s, extra_block = (np.array(x) for x in zip(*blend_starts))
        order = np.argsort(np.concatenate([owner_s, extra_s]), kind="stable")
        owner_s = np.concatenate([owner_s, extra_s])[order]
        owners = np.concatenate([owners, extra_block.astype(np.intp)])[order]
    start = np.asarray(blocks[0].start_mm if blocks else (0.0, 0.0, 0.0), float)
    if geometry.n_elements:
        start = geometry.evaluate(np.zeros(1, np.intp), np.zeros(1), 0)[0][0]
    arrays = [np.array([b.line for b in blocks], np.intp), np.array([b.feed_mm_s for b in blocks], float),
              owner_s, owners]
    freeze(*arrays, start)
    return Path(blocks, settings, s, start, block_s, block_end, table,
                _joints(blocks, geometry, table, events, settings), tuple(events), geometry, *arrays)


def _joints(blocks, geometry: Geometry, table: ElementTable, events, settings) -> JointTable:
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
    stop_flags = np.array([_stops_here(b) for b in blocks], bool)
    cum_stop = np.concatenate([[0], np.cumsum(stop_flags)])
    exact = cum_stop[np.maximum(first_after, last_before)] - cum_stop[last_before] > 0
    event_blocks = np.array(sorted(ev.block_index for ev in events if ev.kind != "exact_stop"), np.intp)
    has_event = (np.searchsorted(event_blocks, first_after) - np.searchsorted(event_blocks, last_before)) > 0
    s = geometry.s_start_mm[right]
    out = JointTable(s, t_in, t_out, k_in, k_out, angle, first_after,
                     angle < settings.tangent_tolerance_rad, exact,
                     table.rapid[left] != table.rapid[right], has_event)
    freeze(*(getattr(out, f) for f in out.__dataclass_fields__))
    return out
