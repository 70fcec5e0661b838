"""A per-block path builder: the test oracle of :func:`controller.path.build_path`.

``build_path_reference(blocks, settings)`` builds the Path with one Python step per block
(grouping, line lengths, neighbours, corner search, layout along s as a running sum,
exact-stop flags), where ``build_path`` reads the blocks as columns.  It shares the builder's
helpers for what is the same in both (splines, arcs, blends, events, joint geometry), so a
comparison checks the columnar parts.  ``tests/path/test_builder_fast.py`` checks that both
give the same Path (:func:`differences`, numbers within 1e-12 relative) and raise the same
errors.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from controller.errors import NcProgramError
from controller.nc.blocks import Block, Motion, PathMode
from controller.path.blend import (
    BLEND_KIND_CODE, ROUNDING_MODES, BlendSegment, blend_segments, plan_blend, spanning_blends,
)
from controller.path.builder import (
    _COMPRESSED_CODE, _INTERPOLATING, _SPLINE_CODE, _build_spline, _Group, _joints, _piece_tangent,
    _spline_pieces, _start_tangent,
)
from controller.path.compressor import compress_runs
from controller.path.elements import ARC, CURVE, LINE, Geometry
from controller.path.frenet import freeze
from controller.path.interpolating import build_interpolating
from controller.path.lines_arcs import ArcFamily, LineFamily, resolve_arc
from controller.path.path import ElementTable, Path, PathEvent
from controller.path.settings import ZERO_LENGTH_MM, PathSettings, resolve_settings
from controller.perf import paused_gc


def build_path_reference(blocks, settings=None) -> Path:
    """``build_path`` by the per-block reference pipeline."""
    blocks = tuple(blocks)
    with paused_gc():  # as build_path does, so benchmarks compare the builders alone
        return _build(blocks, resolve_settings(settings))


def _group_blocks(blocks: tuple[Block, ...], settings: PathSettings) -> list[_Group]:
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
        elif b.motion is Motion.EVENT and settings.events.block_hold(b) is None:
            groups.append(_Group("zero", i, i))  # a machine function that takes no time
        else:
            groups.append(_Group("event", i, i))
        i += 1
    return groups


def _compress(blocks, groups: list[_Group], settings: PathSettings) -> list[_Group]:
    """The compressor's runs (controller.path.compressor) replace their line and zero groups."""
    n = len(blocks)
    eligible = np.array([b.motion is Motion.LINEAR and not _stops_here(b) for b in blocks], bool)
    kind_of = {g.first: g.kind for g in groups}
    eligible &= np.array([kind_of.get(i) in ("line", "zero") for i in range(n)], bool)
    length = np.array([math.dist(b.start_mm, b.end_mm) if b.motion in (Motion.RAPID, Motion.LINEAR)
                       and kind_of.get(i) == "line" else 0.0 for i, b in enumerate(blocks)])
    runs = compress_runs(blocks, eligible, length, settings.compressor)
    if not runs:
        return groups
    out, r = [], 0
    for group in groups:
        while r < len(runs) and runs[r].last < group.first:
            r += 1
        if r < len(runs) and runs[r].first <= group.first <= runs[r].last:
            if group.first == runs[r].first:
                merged = _Group("compressed", runs[r].first, runs[r].last)
                _spline_pieces(merged, runs[r].build, settings, _COMPRESSED_CODE)
                out.append(merged)
            continue
        out.append(group)
    return out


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
        _build_spline(group, blocks, settings)


def _build(blocks: tuple[Block, ...], settings: PathSettings) -> Path:
    groups = _group_blocks(blocks, settings)
    for group in groups:
        _build_group(group, blocks, settings)
    groups = _compress(blocks, groups, settings)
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
    trims: dict[int, list] = {}  # group -> [cut at the start, cut at the end, blend segment, leading segment]
    group_of = {groups[g].first: g for g, _, _ in corners} | {groups[g].first: g for _, g, _ in corners}
    spans = spanning_blends(blocks, [(groups[a].first, groups[b].first, c) for a, b, c in corners], settings)
    for span in spans:  # one curve over several short blocks
        g_first, *g_inner, g_last = (group_of[k] for k in span.blocks)
        trims.setdefault(g_first, [0.0, 0.0, None, None])[1:3] = [span.cut_in_mm, span.segments[0]]
        for g, seg in zip(g_inner, span.segments[1:-1]):
            trims[g] = [groups[g].pieces[0][2], 0.0, None, seg]
        trims.setdefault(g_last, [0.0, 0.0, None, None])[0::3] = [span.cut_out_mm, span.segments[-1]]
    spanned = {c for span in spans for c in span.corners}
    corners = [c for n, c in enumerate(corners) if n not in spanned]
    for (g_in, g_out, blend), seg in zip(corners, blend_segments([c[2] for c in corners])):
        trims.setdefault(g_in, [0.0, 0.0, None, None])[1:3] = [blend.trim_mm, seg]
        trims.setdefault(g_out, [0.0, 0.0, None, None])[0] = blend.trim_mm
    for g, (cut_start, cut_end, seg, lead) in trims.items():
        group = groups[g]
        _, (start, end), length, kind_code, first, last = group.pieces[0]
        a, b = np.asarray(start, float), np.asarray(end, float)
        m = (b - a) / length
        group.pieces = [] if lead is None else [(CURVE, lead, lead.length_mm, BLEND_KIND_CODE, first, last)]
        if length - cut_start - cut_end > ZERO_LENGTH_MM:
            group.pieces.append((LINE, (tuple(a + cut_start * m), tuple(b - cut_end * m)),
                                 length - cut_start - cut_end, kind_code, first, last))
        if seg is not None:
            group.pieces.append((CURVE, seg, seg.length_mm, BLEND_KIND_CODE, first, last))


def _cycle_events(blocks, groups, events, block_s, length_mm, times) -> list[PathEvent]:
    """Spindle waits (block by block: the speed reached so far), program start and end."""
    out = []
    if times.spindle_accel_rpm_s is not None:
        reached = 0.0
        next_move = times.spindle_wait == "next_move"
        for group in groups:
            for i in range(group.first, group.last + 1):
                b = blocks[i]
                if b.motion is Motion.EVENT and b.stop_code.upper() in ("M5", "M05"):
                    reached = 0.0
                elif (group.kind in ("line", "arc", "spline", "compressed")
                      and (next_move or b.motion is not Motion.RAPID)):
                    # "next_move": the speed commanded before this block; "feed": this block's
                    rpm = (blocks[i - 1].modal.spindle_rpm if i > 0 else 0.0) if next_move else b.modal.spindle_rpm
                    if rpm != reached and rpm != 0.0:
                        out.append(PathEvent("spindle", float(block_s[i]), i, b.line,
                                             abs(rpm - reached) / times.spindle_accel_rpm_s + times.spindle_settle_s,
                                             f"S{abs(rpm):g}", "spindle"))
                    reached = rpm
    if blocks and times.program_start_s > 0:
        out.append(PathEvent("program_start", 0.0, 0, 0, times.program_start_s, "", "other"))  # line 0: before the first
    if blocks and times.program_end_s > 0 and not any(ev.kind == "program_end" for ev in events):
        out.append(PathEvent("program_end", length_mm, len(blocks) - 1, blocks[-1].line, times.program_end_s,
                             "", "other"))
    return out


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
                b = blocks[group.first]
                kind, hold_s, category = settings.events.block_hold(b)
                events.append(PathEvent(kind, s, group.first, b.line, hold_s, b.stop_code, category))
            continue
        s0 = s
        for family, geom, length, kind_code, first, last in group.pieces:
            if s > s0 and isinstance(geom, BlendSegment):
                blend_starts.append((s, first))
            store = line_ends if family == LINE else arcs if family == ARC else curves
            rows.append((family, len(store), s, length, kind_code, first, last))
            store.append(geom)
            s += length
        if group.kind in ("spline", "compressed"):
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
    events += _cycle_events(blocks, groups, events, block_s, s, settings.events)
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
                _joints(np.array([_stops_here(b) for b in blocks], bool), geometry, table, events, settings),
                tuple(events), geometry, *arrays)


RTOL = 1e-12  # relative tolerance of numbers in ``differences``
ATOL = 1e-15  # and the absolute one, for numbers near zero (as tests/benchmarks/metrics_snapshot)


def differences(a, b, where: str = "path", limit: int = 20) -> list[str]:
    """Where two object graphs differ: numbers beyond ``RTOL`` relative (``ATOL`` absolute near
    zero; NaN equals NaN), array dtypes, shapes and write flags, other values, and recursively
    tuples, lists, dicts and the attributes (``__dict__`` and slots) of objects.  A Python float
    and a numpy float of the same value are the same.  An empty list: the same."""
    out: list[str] = []
    _diff(a, b, where, set(), out, limit)
    return out


def _close(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind not in "fc":
        return bool(np.array_equal(a, b))
    both_nan = np.isnan(a) & np.isnan(b)
    with np.errstate(invalid="ignore"):  # inf - inf
        ok = np.abs(a - b) <= RTOL * np.maximum(np.abs(a), np.abs(b)) + ATOL
    return bool(np.all(ok | both_nan | (a == b)))  # a == b: equal infinities


def _slots(obj) -> list[str]:
    names = []
    for cls in type(obj).__mro__:
        slots = getattr(cls, "__slots__", ())
        names.extend([slots] if isinstance(slots, str) else slots)
    return [k for k in names if k not in ("__weakref__", "__dict__")]


_NUMBER = (float, np.floating)


def _diff(a, b, where, seen, out, limit) -> None:
    if a is b or len(out) >= limit or (id(a), id(b)) in seen:  # one object: the same
        return
    seen.add((id(a), id(b)))
    if isinstance(a, _NUMBER) and isinstance(b, _NUMBER):
        if not _close(a, b):
            out.append(f"{where}: {a!r} != {b!r}")
    elif type(a) is not type(b):
        out.append(f"{where}: {type(a).__name__} != {type(b).__name__}")
    elif isinstance(a, np.ndarray):
        if (a.dtype, a.shape, a.flags.writeable) != (b.dtype, b.shape, b.flags.writeable):
            out.append(f"{where}: {a.dtype}{a.shape} write={a.flags.writeable} != "
                       f"{b.dtype}{b.shape} write={b.flags.writeable}")
        elif a.dtype == object:
            for k, (x, y) in enumerate(zip(a.ravel(), b.ravel())):
                _diff(x, y, f"{where}[{k}]", seen, out, limit)
        elif not _close(a, b):
            out.append(f"{where}: values differ")
    elif isinstance(a, (bool, int, str, bytes, type(None), enum.Enum, np.generic)):
        if a != b:
            out.append(f"{where}: {a!r} != {b!r}")
    elif isinstance(a, (list, tuple)):
        if len(a) != len(b):
            out.append(f"{where}: length {len(a)} != {len(b)}")
        for k, (x, y) in enumerate(zip(a, b)):
            _diff(x, y, f"{where}[{k}]", seen, out, limit)
    elif isinstance(a, dict):
        if len(a) != len(b):
            out.append(f"{where}: {len(a)} items != {len(b)}")
        for k, (x, y) in enumerate(zip(a.values(), b.values())):  # keys may be ids
            _diff(x, y, f"{where}{{{k}}}", seen, out, limit)
    elif callable(a) and not hasattr(a, "__dict__"):
        if a != b:
            out.append(f"{where}: {a!r} != {b!r}")
    else:
        attrs = getattr(a, "__dict__", None)
        names = _slots(a)
        if attrs is not None:
            if set(attrs) != set(b.__dict__):
                out.append(f"{where}: attributes {sorted(set(attrs) ^ set(b.__dict__))}")
            for k in attrs:
                if k in b.__dict__:
                    _diff(attrs[k], b.__dict__[k], f"{where}.{k}", seen, out, limit)
        for k in names:
            _diff(getattr(a, k, None), getattr(b, k, None), f"{where}.{k}", seen, out, limit)
        if attrs is None and not names and a != b:
            out.append(f"{where}: {a!r} != {b!r}")
