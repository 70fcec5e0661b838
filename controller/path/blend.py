"""Corner rounding G641 / G642 / G645: a Zhao-type cubic B-spline at line–line corners.

Sinumerik rounds the corner between two blocks according to the path mode of the
block whose end is the corner.  vcnc models it at corners between two G1 lines:

Blend (DOMAIN.md §2, after Zhao et al. 2013)
    Corner P, unit directions m1 (in) and m2 (out), 2β = the change of direction,
    β = ½·arccos(m1·m2).  The cubic B-spline with knots [0,0,0,0,½,1,1,1,1] and the
    five control points

        P0 = P − (d1+d2)·m1,  P1 = P − d2·m1,  P2 = P,  P3 = P + d2·m2,  P4 = P + (d1+d2)·m2

    (d1 = r·d2, r = ``DEFAULT_RATIO`` = 0.25) replaces the corner; the two lines are
    trimmed by d1+d2 each.  P0, P1, P2 lie on the line in and P2, P3, P4 on the line
    out, so the blend is tangent to both lines with zero curvature at both ends: the
    path stays G2-continuous (position, tangent and curvature), no knee is left and
    the planner limits the speed through the blend by its curvature (centripetal
    acceleration and jerk) like on any curve.
    Deviation at the corner: |B(½) − P| = (d2/2)·sin β; largest curvature (at u = ½):
    κmax = 4·sin β/(3·d2·cos²β) = (2/3)·tan²β/ε for d2 = 2ε/sin β.  The corner point
    is the point of the CAM polyline farthest from the blend, so the two-sided
    (Hausdorff) deviation of the blend from the polyline is (d2/2)·sin β.

G642 / G645 (also CYCLE832 and LinuxCNC ``G64 P``): tolerance
    d2 = 2ε/sin β with ε = the block's ``CTOL=`` (``Modal.contour_tolerance_mm``),
    else the machine's ``controller.rounding_tolerance_mm``
    (``PathSettings.rounding_tolerance_mm``).  ε is applied to the contour (the
    distance of the path from the corner point), which bounds each axis' deviation
    too, so it is at least as strict as Sinumerik's per-axis MD33100/MD33120.
G641: distance
    The blend starts ``ADIS=`` (``Modal.rounding_distance_mm``) before the corner and
    ends ADIS after it: d1 + d2 = ADIS.  Without a programmed ADIS vcnc uses the
    machine rounding tolerance as ε, as for G642 (a vcnc choice; the real controller
    may treat a missing ADIS as 0, i.e. G64 behaviour: not verified against the
    Programming Manual).  ADIS=0 or CTOL=0 means no rounding (the corner runs as G64
    with the knee rule).
Length limit
    d1 + d2 ≤ half of the shorter adjacent line (d2 ≤ min(l1, l2)/(2(1+r)), DOMAIN.md
    §2), so two blends on one line never overlap and the line never runs backwards.
    When it binds, d2 is shrunk: the deviation is then smaller than ε, never larger
    (G641: the blend starts closer to the corner than ADIS).  In G642/G645 a chain of two
    or more corners where it binds is rounded over several blocks instead (below).

Rounding over several short blocks (G642/G645, :func:`spanning_blends`)
    Where the length limit binds at two or more consecutive corners of G642/G645 G1
    blocks (a dense CAM polyline: the blend each corner needs is longer than half its
    blocks), the corners of that chain are not rounded one by one: one curve replaces the
    polyline from a point A on the block into the first corner to a point B on the block
    out of the last, as the controller's smoothing does over several blocks.  A lies
    min((1 + r)·d2(ε, β), l/2) before the first corner (the trim the corner asks for,
    at most half its block, so the blend at the corner before keeps its half), B as far
    after the last.  The curve is the least-squares cubic B-spline
    (:func:`controller.path.compressor.fit_points`) of A, two points on each end's line, and
    the corners, leaving A along the line in and arriving at B along the line out (tangent
    continuous there, C2 inside), with knots inserted until every corner and line point is
    within ε (CTOL or the machine tolerance).  A chain whose fit fails keeps its
    one-by-one blends.  Each block of the chain owns the part of the curve between its
    corners (the first block: from A, the last: to B).

Which corners are rounded (every other corner runs as G64, with the knee rule)
    Only corners between two G1 lines (both non-zero length; zero-length blocks in
    between are skipped, as the path builder does) whose turn is above the builder's
    tangent tolerance and below ``MAX_TURN_RAD`` (a reversal has no blend: the curve
    would have a cusp).  No blend at exact stops (G9, G60/G61 on a block ending at the
    corner, also a zero-length one), at M0/M1/M2/M30 and dwells (the lines are not
    neighbours then), at G0 lines (rapid↔feed changes and G0–G0 corners: ``ADISPOS``
    and ``CTOLG0`` are not simulated), and at corners with an arc or a spline on
    either side.  G645's extra rounding of tangential joints with curvature jumps is
    not modelled: G645 behaves like G642 at line–line corners.

The blend element is a spline element (``CurveSegment`` of a ``PiecewiseCurve`` built
by :class:`scipy.interpolate.BSpline`, of its own kind "blend" in
:data:`~controller.path.path.KIND_NAMES`) that belongs to the block ending at the corner:
its s range is the end of that block, so ``Path.line_at``, ``block_at`` and ``feed_at``
name that block's NC line and feed, and the next block begins where the blend ends.  All
blends of a path share one curve (blend k on u ∈ [k, k+1]) and one arc-length table
(:func:`blend_segments`), so N blends cost a few vectorised passes to build, and
``Geometry.evaluate`` evaluates the points of all of them in one batch
(:class:`~controller.path.elements.CurveBatch`).  The builder also adds
each blend start to ``Path.owner_s_mm`` (same block), so ``Path.sample_s`` samples it: the
planner grid never looks between two samples that are both on straight lines.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline, PPoly

from controller.nc.blocks import Block, Motion, PathMode
from controller.path.arclength import ArcLengthTable
from controller.path.compressor import fit_points, polyline_distance
from controller.path.piecewise import PiecewiseCurve
from controller.path.elements import CurveSegment, table_u_of_s
from controller.path.path import KIND_NAMES
from controller.path.settings import ZERO_LENGTH_MM, PathSettings

ROUNDING_MODES = (PathMode.ROUND_DISTANCE, PathMode.ROUND_TOLERANCE, PathMode.ROUND_TANGENT)
#: r = d1/d2 of the Zhao blend (DOMAIN.md §2: "0.25 is a common default").
DEFAULT_RATIO = 0.25
#: Largest change of direction that gets a blend, rad: at a reversal (π) the blend would
#: have a cusp.  π − 1e-3 rad is a turn of 179.94°.
MAX_TURN_RAD = math.pi - 1e-3
#: Knot vector of the five-point cubic blend.
KNOTS = np.array([0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0])
#: Kind code of a blend element (index into controller.path.path.KIND_NAMES: "blend").
BLEND_KIND_CODE = KIND_NAMES.index("blend")



@dataclass(frozen=True, slots=True)
class CornerBlend:
    """One corner to round (the plan; :func:`blend_segments` makes the elements).

    ``block`` (index into the blocks) ends at the corner and owns the blend;
    ``trim_mm`` = d1 + d2 is cut from the end of the line in and from the start of the
    line out; ``deviation_mm`` = (d2/2)·sin β is the distance of the blend from the
    corner; ``limited``: the length limit made d2 smaller than the mode asked for.
    """

    block: int
    corner_mm: tuple[float, float, float]
    direction_in: tuple[float, float, float]  # unit m1
    direction_out: tuple[float, float, float]  # unit m2
    turn_rad: float  # 2β
    d2_mm: float
    ratio: float  # r = d1/d2
    limited: bool

    @property
    def trim_mm(self) -> float:
        return (1.0 + self.ratio) * self.d2_mm

    @property
    def deviation_mm(self) -> float:
        return 0.5 * self.d2_mm * math.sin(0.5 * self.turn_rad)

    @property
    def max_curvature_1_mm(self) -> float:
        """κmax = 4·sin β/(3·d2·cos²β), at the middle of the blend, 1/mm."""
        beta = 0.5 * self.turn_rad
        return 4.0 * math.sin(beta) / (3.0 * self.d2_mm * math.cos(beta) ** 2)


def zhao_control_points(corner_mm, m_in, m_out, d2_mm, ratio=DEFAULT_RATIO) -> np.ndarray:
    """The five control points P0..P4 of the blend at ``corner_mm`` (module docstring), mm.

    ``corner_mm``, ``m_in``, ``m_out``: (3,) or (N, 3) (unit directions); ``d2_mm`` and
    ``ratio``: scalars or (N, 1).  Returns (5, 3), or (N, 5, 3) for N corners.
    """
    p = np.asarray(corner_mm, float)
    m1, m2 = np.asarray(m_in, float), np.asarray(m_out, float)
    a = (1.0 + ratio) * d2_mm  # d1 + d2, the trim of each line
    return np.stack([p - a * m1, p - d2_mm * m1, p, p + d2_mm * m2, p + a * m2], axis=-2)


def zhao_d2_mm(tolerance_mm: float, beta_rad: float) -> float:
    """Zhao's d2 = 2ε/sin β (mm): the blend passes ε from the corner; β = half the turn, rad."""
    return 2.0 * tolerance_mm / math.sin(beta_rad)


def blend_d2(mode: PathMode, turn_rad: float, tolerance_mm: float | None, distance_mm: float | None,
             l_in_mm: float, l_out_mm: float, ratio: float = DEFAULT_RATIO) -> tuple[float, bool]:
    """d2 (mm) of the blend and whether the length limit bound it.

    G641 (``ROUND_DISTANCE``) with ``distance_mm`` (ADIS): d1 + d2 = ADIS; otherwise
    (G642, G645, G641 without ADIS) ``tolerance_mm`` ε: d2 = 2ε/sin β.  The result is
    at most min(l_in, l_out)/(2(1 + r)).
    """
    if mode is PathMode.ROUND_DISTANCE and distance_mm is not None:
        d2 = distance_mm / (1.0 + ratio)
    else:
        d2 = zhao_d2_mm(tolerance_mm, 0.5 * turn_rad)
    cap = min(l_in_mm, l_out_mm) / (2.0 * (1.0 + ratio))
    if d2 > cap:
        return cap, True
    return d2, False


def _stops(block: Block) -> bool:
    return block.exact_stop or block.modal.path_mode is PathMode.EXACT_STOP


def plan_blend(blocks: Sequence[Block], i: int, j: int, settings: PathSettings,
               ratio: float = DEFAULT_RATIO) -> CornerBlend | None:
    """The blend at the corner where block ``i`` ends and block ``j`` begins, or None.

    Blocks strictly between ``i`` and ``j`` must be zero-length motion blocks (the
    caller's job).  None when the corner is not rounded (see the module docstring).
    """
    a, b = blocks[i], blocks[j]
    modal = a.modal
    if (not settings.rounding or modal.path_mode not in ROUNDING_MODES
            or a.motion is not Motion.LINEAR or b.motion is not Motion.LINEAR
            or any(_stops(blocks[k]) for k in range(i, j))):
        return None
    distance, tolerance = modal.rounding_distance_mm, _tolerance(modal, settings)
    if modal.path_mode is not PathMode.ROUND_DISTANCE:
        distance = None
    if (distance if distance is not None else tolerance) <= 0.0:
        return None  # ADIS=0 / CTOL=0: no rounding
    m1, l_in = _direction(a.start_mm, a.end_mm)
    m2, l_out = _direction(b.start_mm, b.end_mm)
    if l_in <= ZERO_LENGTH_MM or l_out <= ZERO_LENGTH_MM:
        return None
    cross = (m1[1] * m2[2] - m1[2] * m2[1], m1[2] * m2[0] - m1[0] * m2[2], m1[0] * m2[1] - m1[1] * m2[0])
    turn = math.atan2(math.hypot(*cross), m1[0] * m2[0] + m1[1] * m2[1] + m1[2] * m2[2])
    if not settings.tangent_tolerance_rad <= turn <= MAX_TURN_RAD:
        return None
    d2, limited = blend_d2(modal.path_mode, turn, tolerance, distance, l_in, l_out, ratio)
    if (1.0 + ratio) * d2 <= ZERO_LENGTH_MM:
        return None
    return CornerBlend(i, tuple(map(float, a.end_mm)), m1, m2, turn, d2, ratio, limited)


def _tolerance(modal, settings: PathSettings) -> float:
    """ε of a corner: ``CTOL=`` where programmed, else the machine rounding tolerance, mm."""
    return settings.rounding_tolerance_mm if modal.contour_tolerance_mm is None else modal.contour_tolerance_mm


def _direction(start, end) -> tuple[tuple[float, float, float], float]:
    d = (end[0] - start[0], end[1] - start[1], end[2] - start[2])
    length = math.dist(start, end)
    if length == 0.0:
        return (0.0, 0.0, 0.0), 0.0
    return (d[0] / length, d[1] / length, d[2] / length), length


# --- elements: all blends of a path share one curve and one arc-length table -----------


class _TableSlice:
    """The part of a shared :class:`ArcLengthTable` on [u_a, u_b], with s = 0 at u_a."""

    __slots__ = ("table", "u_a", "u_b", "s0", "length_mm", "u_nodes")

    def __init__(self, table: ArcLengthTable, u_a: float, u_b: float, s0: float, s1: float):
        self.table, self.u_a, self.u_b, self.s0 = table, u_a, u_b, s0
        self.length_mm = s1 - s0
        nodes = table.u_nodes
        self.u_nodes = nodes[np.searchsorted(nodes, u_a): np.searchsorted(nodes, u_b, side="right")]

    def s_of_u(self, u: np.ndarray) -> np.ndarray:
        u = np.clip(np.asarray(u, float), self.u_a, self.u_b)
        return np.clip(self.table.s_of_u(u) - self.s0, 0.0, self.length_mm)

    def u_of_s(self, s_mm: np.ndarray, newton: bool = False) -> np.ndarray:
        return table_u_of_s(self.table, s_mm, self.s0, self.length_mm, self.u_a, self.u_b, newton)


class BlendSegment(CurveSegment):
    """One corner blend: u ∈ [k, k + 1] of the path's shared blend curve (a CurveSegment).

    All blends of a path have the same ``curve`` and ``shared_table``, so
    :class:`~controller.path.elements.Geometry` evaluates them in one batch.
    """

    def __init__(self, curve: PiecewiseCurve, table: ArcLengthTable, k: int, s0: float, s1: float):
        self.curve = curve
        self.u_a, self.u_b = float(k), float(k + 1)
        self.table = _TableSlice(table, self.u_a, self.u_b, s0, s1)
        self.length_mm = s1 - s0
        self.shared_table, self.s0_mm = table, s0


def _basis_ppoly() -> np.ndarray:
    """Power-basis coefficients (4, 2, 5) of the five B-spline basis functions on the two spans
    (c[m] = B^(3−m)(span start)/(3−m)!, as :meth:`PiecewiseCurve.from_bspline` converts)."""
    spl = BSpline(KNOTS, np.eye(5), 3, extrapolate=False)
    return np.stack([spl(np.array([0.0, 0.5]), nu=3 - m) / math.factorial(3 - m) for m in range(4)])


_BASIS = _basis_ppoly()


def blend_segments(blends: Sequence[CornerBlend]) -> list[BlendSegment]:
    """The blend elements of ``blends``, in order: one shared curve (blend k on u ∈ [k, k+1])
    and one arc-length table, so N blends cost a few vectorised passes, not N curve builds."""
    if not blends:
        return []
    ctrl = zhao_control_points(np.array([b.corner_mm for b in blends], float),
                               np.array([b.direction_in for b in blends], float),
                               np.array([b.direction_out for b in blends], float),
                               np.array([b.d2_mm for b in blends], float)[:, None],
                               np.array([b.ratio for b in blends], float)[:, None])  # (N, 5, 3)
    n = len(blends)
    coeffs = np.einsum("msi,nic->mnsc", _BASIS, ctrl).reshape(4, 2 * n, 3)
    curve = PiecewiseCurve(PPoly(coeffs, 0.5 * np.arange(2 * n + 1), extrapolate=True))
    table = ArcLengthTable(curve, 0.0, float(n))
    s_at = table.s_of_u(np.arange(n + 1, dtype=float))
    return [BlendSegment(curve, table, k, float(s_at[k]), float(s_at[k + 1])) for k in range(n)]


# --- rounding over several short blocks ------------------------------------------------

#: Points on each end's line (between A and the first corner, the last corner and B) that the
#: spanning curve must also pass within ε of, so it stays on the line there.  Two points leave
#: no room for a bulge of a cubic span between A and the corner (with A, the corner and the
#: tangent that is five conditions on that part of the curve).
LINE_POINTS = 2
SPAN_MODES = (PathMode.ROUND_TOLERANCE, PathMode.ROUND_TANGENT)


class SpanSegment(BlendSegment):
    """The part u ∈ [u_a, u_b] of a spanning curve that one block owns (a BlendSegment: its
    start is sampled like a blend start when it begins inside its block)."""

    def __init__(self, curve: PiecewiseCurve, table: ArcLengthTable, u_a: float, u_b: float,
                 s0: float, s1: float):
        self.curve = curve
        self.u_a, self.u_b = float(u_a), float(u_b)
        self.table = _TableSlice(table, self.u_a, self.u_b, s0, s1)
        self.length_mm = s1 - s0
        self.shared_table, self.s0_mm = table, s0


@dataclass(frozen=True, eq=False)
class SpanningBlend:
    """One curve over the blocks ``blocks`` (in order), replacing the corners ``corners``
    (indices into the list given to :func:`spanning_blends`).

    ``cut_in_mm`` is cut from the end of ``blocks[0]`` (A to its end), ``cut_out_mm`` from the
    start of ``blocks[-1]``; ``segments[k]`` is the part of the curve that ``blocks[k]`` owns;
    ``deviation_mm`` the largest distance |C(t_i) − Q_i| of a corner or line point.
    """

    corners: tuple[int, ...]
    blocks: tuple[int, ...]
    cut_in_mm: float
    cut_out_mm: float
    segments: tuple[SpanSegment, ...]
    deviation_mm: float


def spanning_blends(blocks: Sequence[Block], corners: Sequence[tuple[int, int, CornerBlend]],
                    settings: PathSettings) -> list[SpanningBlend]:
    """The chains of two or more consecutive length-limited G642/G645 corners, each as one curve.

    ``corners``: (block in, block out, plan) of the rounded corners in path order (the builder's
    list).  Consecutive means the block out of one corner is the block into the next.
    """
    out, k, n = [], 0, len(corners)
    while k < n:
        m = k
        while (m + 1 < n and _spans(blocks, corners[m]) and _spans(blocks, corners[m + 1])
               and corners[m][1] == corners[m + 1][0]):
            m += 1
        if m > k:
            span = _spanning_blend(blocks, corners, k, m, settings)
            if span is not None:
                out.append(span)
        k = m + 1
    return out


def _spans(blocks, corner) -> bool:
    i, _, plan = corner
    return plan.limited and blocks[i].modal.path_mode in SPAN_MODES


def _spanning_blend(blocks, corners, k: int, m: int, settings: PathSettings) -> SpanningBlend | None:
    chain = corners[k : m + 1]
    eps = min(_tolerance(blocks[i].modal, settings) for i, _, _ in chain)
    first, last = chain[0], chain[-1]
    m_in, m_out = np.asarray(first[2].direction_in), np.asarray(last[2].direction_out)
    corner_pts = np.array([c[2].corner_mm for c in chain], float)
    l_in = math.dist(blocks[first[0]].start_mm, blocks[first[0]].end_mm)
    l_out = math.dist(blocks[last[1]].start_mm, blocks[last[1]].end_mm)
    want_in = (1.0 + first[2].ratio) * zhao_d2_mm(eps, 0.5 * first[2].turn_rad)
    want_out = (1.0 + last[2].ratio) * zhao_d2_mm(eps, 0.5 * last[2].turn_rad)
    cut_in, cut_out = min(want_in, 0.5 * l_in), min(want_out, 0.5 * l_out)
    f = np.arange(LINE_POINTS + 1)[:, None] / (LINE_POINTS + 1)  # 0, 1/3, 2/3
    head = corner_pts[0] - (1.0 - f) * cut_in * m_in  # A and the line points before the first corner
    tail = corner_pts[-1] + (f[1:] * cut_out) * m_out
    b_pt = corner_pts[-1] + cut_out * m_out
    # the corners and the middle of each block between them (so the polyline is close to the
    # curve both ways): corner q is row 2q of `inner`
    mids = 0.5 * (corner_pts[:-1] + corner_pts[1:])
    inner = np.empty((2 * len(corner_pts) - 1, 3))
    inner[0::2], inner[1::2] = corner_pts, mids
    pts = np.vstack([head, inner, tail, b_pt])
    t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    fit = fit_points(t, pts, 3, 1, eps, tangents=(m_in, m_out))
    if fit is None:
        return None
    knots, coef, dev = fit
    polyline = np.vstack([head[:1], corner_pts, b_pt[None]])  # segment 0: A → first corner
    n_c = len(corner_pts)
    seg_of_row = np.concatenate([np.zeros(len(head), np.intp), np.repeat(np.arange(1, n_c + 1), 2)[:-1],
                                 np.full(len(tail) + 1, n_c, np.intp)])
    u_check = np.linspace(0.0, float(t[-1]), 8 * len(t) + 1)
    row = np.clip(np.searchsorted(t, u_check, side="right") - 1, 0, len(t) - 1)
    if polyline_distance(BSpline(knots, coef, 3)(u_check), polyline, seg_of_row[row]).max() > eps:
        return None  # the curve leaves the contour tolerance between its points
    curve = PiecewiseCurve.from_bspline(knots, coef, 3)
    table = ArcLengthTable(curve, 0.0, float(t[-1]))
    u = np.concatenate([[0.0], t[len(head) : len(head) + len(inner) : 2], [t[-1]]])
    s_at = table.s_of_u(u)
    segments = tuple(SpanSegment(curve, table, u[q], u[q + 1], float(s_at[q]), float(s_at[q + 1]))
                     for q in range(len(u) - 1))
    block_list = (first[0],) + tuple(c[1] for c in chain)
    return SpanningBlend(tuple(range(k, m + 1)), block_list, cut_in, cut_out, segments, dev)

