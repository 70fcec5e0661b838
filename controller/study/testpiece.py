"""Test piece programs: a warped free-form band -> CAM points -> Sinumerik programs (G1, BSPLINE, CSPLINE).

The part of Msaddek et al. (2018) is a "left form" (warped) free-form surface finished with a
ball-end mill Ø6 at 4.8 m/min, CAM tolerance 25 µm, in 10 mm wide bands.  Its drawing is not
published, so this module makes a surface of the same kind, with everything the paper's
interpolation errors come from:

* convex zones (a bump) and concave zones (a dimple), both gentle enough for the tool
  (every concave curvature radius is well above the tool radius, so the normal offset is the
  true ball-centre surface),
* a hyperbolic-paraboloid warp (the "left form") and a gentle undulation along the passes,
* a sharp V crease (a concave edge): the ball touches both flanks there and its centre path has
  a **tangency discontinuity** (a corner of about 50° in every pass),
* zig-zag raster passes linked by short step-over moves along the part edge: 90° corners.

Surface (mm), z = f(x, y) on the band x ∈ [0, 80], y ∈ [0, 10]::

    f = g(x, y) + k·|δ|·exp(−δ²/(2σc²)),   δ = x − xc − t·(y − 5)
    g = A1·exp(−((x−x1)² + a1(y−y1)²)/(2σ1²)) − A2·exp(−((x−x2)² + a2(y−y2)²)/(2σ2²))
        + c·(x−40)(y−5) + a_w·sin(2πx/λ)·(1 + 0.3·sin(2πy/λy))

The crease term is the larger of two smooth *sheets* f± = g ± k·δ·exp(−δ²/(2σc²)), so the
ball-centre height is the larger of the two sheets' normal offsets: Zc = max(O+, O−) with
O± = the offset of f± by R along its unit normal n = (−fx, −fy, 1)/√(1 + fx² + fy²).  The
centre above a given (x, y) comes from the contact point (u, v) with u − R·fx/W = x,
v − R·fy/W = y (W = √(1 + fx² + fy²)), solved by Newton's method.
The tool path is reported at the tool tip: centre − R·ẑ.

CAM linearisation (what a CAM system does with the exact tool path): each pass and each link is
sampled on a fine grid (``grid_mm``), and points are chosen greedily, each chord as long as
possible with (a) every exact path point between its ends within the CAM tolerance of the chord
and (b) a chord no longer than ``max_step_mm``.  The crease corner and the pass ends are always
points.  The chords are chosen with the tolerance less :data:`ROUNDING_ALLOWANCE_MM` so that the
written (rounded, 0.1 µm) points still keep the tolerance.

Programs: the same points as ``G1`` blocks, as ``BSPLINE`` control points and as ``CSPLINE``
points (:func:`program_text`); :func:`write_programs` writes them atomically.

Two pieces (:data:`PIECES`, :func:`piece_spec`), the same surface, tool, tolerance and passes:

* ``"standard"``: CAM chords of at most 1 mm (``max_step_mm`` = 1), a fine CAM output;
  ``testpiece_<mode>.mpf``.
* ``"paper"``: CAM chords of up to :data:`PAPER_MAX_STEP_MM` (several mm, the order of the
  chords of Msaddek et al.'s programs, whose errors before compensation exceed 1 mm);
  ``testpiece_paper_<mode>.mpf``.  On this surface the 25 µm tolerance, not the step, limits
  every chord beyond about 10 mm (measured: the path's Er is the same for 10 and 15 mm), so
  8 mm is "as long as CAM's maximum step lets it be" in the curved zones and still a
  maximum step in the flat ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from controller.io import atomic_write_bytes

MODES = ("linear", "bspline", "cspline")
#: The test pieces: the standard one and the paper-strength one (module docstring).
PIECES = ("standard", "paper")
#: Longest CAM chord of the paper-strength piece, mm: the paper's order ("several mm"); an
#: estimate, since the paper's programs are not published (module docstring).
PAPER_MAX_STEP_MM = 8.0
# A written point is rounded to 4 decimals (0.1 µm): it moves by at most √3·0.05 µm.  Chords are
# chosen with the tolerance less this allowance, so the written polyline keeps the tolerance.
ROUNDING_ALLOWANCE_MM = 0.0002
COORD_DECIMALS = 4
MIN_TOLERANCE_MM = 0.001
NEWTON_ITERATIONS = 30


@dataclass(frozen=True, slots=True)
class SurfaceSpec:
    """The warped surface z = f(x, y) (see the module docstring); lengths in mm."""

    bump_height_mm: float = 6.0
    bump_centre_mm: tuple[float, float] = (18.0, 5.0)
    bump_sigma_mm: float = 7.0
    bump_y_stretch: float = 0.3  # a1: the bump is longer along y than along x
    dimple_depth_mm: float = 4.0
    dimple_centre_mm: tuple[float, float] = (44.0, 6.0)
    dimple_sigma_mm: float = 6.0
    dimple_y_stretch: float = 0.5
    warp_1_mm: float = 0.015  # c: hyperbolic-paraboloid twist, z += c·(x−40)(y−5)
    wave_height_mm: float = 0.8  # a_w: undulation a_w·sin(2πx/λ)·(1 + 0.3·sin(2πy/λy))
    wave_length_mm: float = 24.0  # λ
    wave_y_length_mm: float = 20.0  # λy
    crease_x_mm: float = 62.0  # xc: the crease line x = xc + t·(y − 5)
    crease_slant: float = 0.4  # t
    crease_slope: float = 0.45  # k: flank slope at the crease (tan of the flank angle)
    crease_sigma_mm: float = 10.0  # σc: how far the crease flanks reach

    def sheet(self, x: np.ndarray, y: np.ndarray, side: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sheet f_side (side = +1 or −1) and its gradient: (f, fx, fy), each shaped like x."""
        bx, by = self.bump_centre_mm
        b = self.bump_height_mm * np.exp(-((x - bx) ** 2 + self.bump_y_stretch * (y - by) ** 2)
                                         / (2 * self.bump_sigma_mm**2))
        b_x = -b * (x - bx) / self.bump_sigma_mm**2
        b_y = -b * self.bump_y_stretch * (y - by) / self.bump_sigma_mm**2
        dx, dy = self.dimple_centre_mm
        m = -self.dimple_depth_mm * np.exp(-((x - dx) ** 2 + self.dimple_y_stretch * (y - dy) ** 2)
                                           / (2 * self.dimple_sigma_mm**2))
        m_x = -m * (x - dx) / self.dimple_sigma_mm**2
        m_y = -m * self.dimple_y_stretch * (y - dy) / self.dimple_sigma_mm**2
        c = self.warp_1_mm
        w, w_x, w_y = c * (x - 40.0) * (y - 5.0), c * (y - 5.0), c * (x - 40.0)
        kx, ky = 2 * np.pi / self.wave_length_mm, 2 * np.pi / self.wave_y_length_mm
        sx, sy = np.sin(kx * x), 1.0 + 0.3 * np.sin(ky * y)
        w = w + self.wave_height_mm * sx * sy
        w_x = w_x + self.wave_height_mm * kx * np.cos(kx * x) * sy
        w_y = w_y + self.wave_height_mm * sx * 0.3 * ky * np.cos(ky * y)
        delta = x - self.crease_x_mm - self.crease_slant * (y - 5.0)
        e = np.exp(-(delta**2) / (2 * self.crease_sigma_mm**2))
        h = side * self.crease_slope * delta * e
        h_d = side * self.crease_slope * e * (1.0 - delta**2 / self.crease_sigma_mm**2)
        f = b + m + w + h
        return f, b_x + m_x + w_x + h_d, b_y + m_y + w_y - self.crease_slant * h_d

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The part surface f = max(f+, f−), mm."""
        return np.maximum(self.sheet(x, y, 1)[0], self.sheet(x, y, -1)[0])

    def crease_x(self, y: float) -> float:
        """x of the crease line at y, mm."""
        return self.crease_x_mm + self.crease_slant * (y - 5.0)


@dataclass(frozen=True, slots=True)
class TestPieceSpec:
    """What to machine and how CAM linearises it (lengths mm, feed mm/min).

    The finishing band is ``x_range_mm`` × [y0, y0 + (passes − 1)·stepover]; pass k runs along
    +x for even k and −x for odd k, linked along y at the part edge.
    """

    __test__ = False  # not a pytest class

    surface: SurfaceSpec = field(default_factory=SurfaceSpec)
    tool_radius_mm: float = 3.0  # ball-end mill Ø6
    tolerance_mm: float = 0.025  # CAM chordal tolerance
    max_step_mm: float = 1.0  # longest chord CAM writes (its "maximum step")
    grid_mm: float = 0.01  # exact-path sampling step used to choose and check chords
    x_range_mm: tuple[float, float] = (0.0, 80.0)
    y_start_mm: float = 0.0
    stepover_mm: float = 1.0
    passes: int = 11  # 10 mm band
    lead_mm: float = 5.0  # horizontal lead-in / lead-out length off the part
    clearance_mm: float = 10.0  # safe height above the highest point
    feed_mm_min: float = 4800.0
    spindle_rpm: float = 24000.0

    def __post_init__(self) -> None:
        if not self.tolerance_mm >= MIN_TOLERANCE_MM:
            raise ValueError(f"tolerance {self.tolerance_mm} mm: must be at least {MIN_TOLERANCE_MM} mm")
        if not self.feed_mm_min > 0:
            raise ValueError(f"feed {self.feed_mm_min} mm/min: must be positive")
        if not (self.grid_mm > 0 and self.max_step_mm > 10 * self.grid_mm):
            raise ValueError("grid_mm must be positive and much smaller than max_step_mm")


@dataclass(frozen=True, eq=False)
class TestPiece:
    """CAM points of the finishing passes, at the tool tip.

    Attributes
    ----------
    spec : TestPieceSpec
    points_mm : (N, 3) array
        The CAM points in cutting order (rounded to 0.1 µm), the first one is where the spline
        starts (the end of the lead-in).
    piece_index : (N,) int array
        Which curve piece each point ends (0 for the first point): pieces alternate pass halves
        (split at the crease) and links.
    corner_index : (K,) int array
        Indices of the points where the exact tool path has a tangency discontinuity (crease
        corners and pass ends).
    """

    __test__ = False

    spec: TestPieceSpec
    points_mm: np.ndarray
    piece_index: np.ndarray
    corner_index: np.ndarray


def _offset_residual(spec: TestPieceSpec, u, v, x, y, side: int):
    """(x, y) of the ball centre for the contact point (u, v), minus the wanted (x, y); and f, W."""
    f, fx, fy = spec.surface.sheet(u, v, side)
    w = np.sqrt(1.0 + fx * fx + fy * fy)
    r = spec.tool_radius_mm
    return u - r * fx / w - x, v - r * fy / w - y, f, w


def ball_centre_mm(spec: TestPieceSpec, x: np.ndarray, y: np.ndarray, side: int) -> np.ndarray:
    """Height of the ball centre above (x, y) on the offset of sheet ``side``, mm (shaped like x).

    Solves u − R·fx/W = x, v − R·fy/W = y for the contact point (u, v) by Newton's method
    with a forward-difference Jacobian (the residual is exact, so is the converged point:
    |residual| < 1e-12 mm), starting from (x, y).
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    u, v = x.copy(), y.copy()
    h = 1e-6
    for _ in range(NEWTON_ITERATIONS):
        gx, gy, f, w = _offset_residual(spec, u, v, x, y, side)
        if max(float(np.max(np.abs(gx), initial=0.0)), float(np.max(np.abs(gy), initial=0.0))) < 1e-12:
            break
        ux, uy, _, _ = _offset_residual(spec, u + h, v, x, y, side)
        vx, vy, _, _ = _offset_residual(spec, u, v + h, x, y, side)
        a, b, c, d = (ux - gx) / h, (vx - gx) / h, (uy - gy) / h, (vy - gy) / h
        det = a * d - b * c
        u, v = u - (d * gx - b * gy) / det, v - (a * gy - c * gx) / det
    else:
        raise RuntimeError("ball-centre offset did not converge")  # pragma: no cover (a bug)
    return f + spec.tool_radius_mm / w


def tool_tip_mm(spec: TestPieceSpec, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Exact tool-tip points (N, 3) above (x, y): (x, y, max(O+, O−) − R)."""
    x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
    z = np.maximum(ball_centre_mm(spec, x, y, 1), ball_centre_mm(spec, x, y, -1)) - spec.tool_radius_mm
    return np.stack([x, y, z], axis=-1)


def crease_corner_x_mm(spec: TestPieceSpec, y: float) -> float:
    """x where the pass at ``y`` crosses the crease: O+ = O− (the ball touches both flanks)."""
    xc = spec.surface.crease_x(y)

    def gap(x: float) -> float:
        xa, ya = np.array([x]), np.array([y])
        return float(ball_centre_mm(spec, xa, ya, 1)[0] - ball_centre_mm(spec, xa, ya, -1)[0])

    return float(brentq(gap, xc - 3 * spec.tool_radius_mm, xc + 3 * spec.tool_radius_mm, xtol=1e-13))


def _chord_deviation(q: np.ndarray, a: int, b: int) -> float:
    """Largest distance of the grid points strictly between a and b to the chord q[a] q[b], mm."""
    if b - a < 2:
        return 0.0
    p0, d = q[a], q[b] - q[a]
    inner = q[a + 1 : b] - p0
    t = np.clip(inner @ d / float(d @ d), 0.0, 1.0)
    return float(np.max(np.linalg.norm(inner - t[:, None] * d, axis=1)))


def linearise(q: np.ndarray, tolerance_mm: float, max_step_mm: float) -> np.ndarray:
    """Greedy CAM chords on exact path samples ``q`` (M, 3): indices of the chosen points.

    Each chord from point a goes to the farthest grid point b whose chord keeps every grid point
    between within ``tolerance_mm`` and is at most ``max_step_mm`` long (exponential then binary
    search on b; the chosen b always satisfies both tests).
    """
    chosen, a, last = [0], 0, len(q) - 1

    def ok(b: int) -> bool:
        return (np.linalg.norm(q[b] - q[a]) <= max_step_mm
                and _chord_deviation(q, a, b) <= tolerance_mm)

    while a < last:
        good, step = a + 1, 1
        bad = None
        while bad is None:
            probe = min(a + 2 * step, last)
            if ok(probe):
                good = probe
                if probe == last:
                    break
                step *= 2
            else:
                bad = probe
        if bad is not None:
            while bad - good > 1:
                mid = (good + bad) // 2
                good, bad = (mid, bad) if ok(mid) else (good, mid)
        chosen.append(good)
        a = good
    return np.array(chosen, np.intp)


def _grid(start: float, end: float, step: float) -> np.ndarray:
    n = max(2, int(math.ceil(abs(end - start) / step)) + 1)
    return np.linspace(start, end, n)


def _pieces(spec: TestPieceSpec) -> list[tuple[np.ndarray, bool]]:
    """Exact-path grid samples of every piece in cutting order, and whether it ends at a corner."""
    x0, x1 = spec.x_range_mm
    pieces = []
    for k in range(spec.passes):
        y = spec.y_start_mm + k * spec.stepover_mm
        xs = spec.surface.crease_x(y)
        xk = crease_corner_x_mm(spec, y) if x0 < xs < x1 else None
        ends = [x0, xk, x1] if xk is not None else [x0, x1]
        if k % 2:
            ends = ends[::-1]
        for a, b in zip(ends[:-1], ends[1:]):
            gx = _grid(a, b, spec.grid_mm)
            pieces.append((tool_tip_mm(spec, gx, np.full_like(gx, y)), True))
        if k + 1 < spec.passes:
            x_edge = ends[-1]
            gy = _grid(y, y + spec.stepover_mm, spec.grid_mm)
            pieces.append((tool_tip_mm(spec, np.full_like(gy, x_edge), gy), True))
    return pieces


def make_testpiece(spec: TestPieceSpec | None = None) -> TestPiece:
    """CAM points of the test piece (deterministic: same spec, same points, bit for bit)."""
    spec = spec or TestPieceSpec()
    design_tol = spec.tolerance_mm - ROUNDING_ALLOWANCE_MM
    points, owner, corners = [], [], []
    for index, (q, ends_at_corner) in enumerate(_pieces(spec)):
        chosen = linearise(q, design_tol, spec.max_step_mm)
        if not points:
            points.append(q[0])
            owner.append(0)
        points.extend(q[chosen[1:]])
        owner.extend([index] * (len(chosen) - 1))
        if ends_at_corner:
            corners.append(len(points) - 1)
    pts = np.round(np.array(points), COORD_DECIMALS) + 0.0  # + 0.0: no negative zeros
    corner_index = np.array(corners[:-1], np.intp)  # the last piece end is the program end
    for arr in (pts, corner_index):
        arr.setflags(write=False)
    owner_arr = np.array(owner, np.intp)
    owner_arr.setflags(write=False)
    return TestPiece(spec, pts, owner_arr, corner_index)


# --- programs ---------------------------------------------------------------------------------


def _fmt(v: float) -> str:
    text = f"{v:.{COORD_DECIMALS}f}"
    return "0.0000" if text == "-0.0000" else text


def _xyz(p) -> str:
    return f"X{_fmt(p[0])} Y{_fmt(p[1])} Z{_fmt(p[2])}"


def program_text(piece: TestPiece, mode: str, command: str, version: str) -> str:
    """The Sinumerik program of ``piece`` in interpolation ``mode`` ("linear", "bspline", "cspline").

    Layout: header comments (command and vcnc version), ``G17 G90 G710 G94``, ``SOFT G64``,
    spindle on, G0 above the lead-in, G1 down and along the lead-in to the first CAM point (the
    spline start), the CAM points (G1 blocks, or BSPLINE / CSPLINE point blocks after the
    spline word), ``G1`` lead-out and retract, G0 to the safe height, spindle off, M30.
    """
    if mode not in MODES:
        raise ValueError(f"mode {mode!r}: choose one of {', '.join(MODES)}")
    spec, pts = piece.spec, piece.points_mm
    z_safe = float(np.ceil(pts[:, 2].max() + spec.clearance_mm))
    first, last = pts[0], pts[-1]
    lead_in = first - [spec.lead_mm, 0.0, 0.0]
    out_dir = 1.0 if spec.passes % 2 else -1.0  # the last pass runs along +x when the count is odd
    lead_out = last + [out_dir * spec.lead_mm, 0.0, 0.0]
    feed = f"{spec.feed_mm_min:g}"
    lines = [
        f"; vcnc test piece: warped free-form band (bump, dimple, twist, V crease), {mode} interpolation",
        f"; made by: {command}  (vcnc {version})",
        f"; {len(pts)} CAM points at the tool tip of a ball-end mill D{2 * spec.tool_radius_mm:g}, "
        f"CAM tolerance {spec.tolerance_mm:g} mm, max step {spec.max_step_mm:g} mm",
        f"; {spec.passes} zig-zag passes along X, stepover {spec.stepover_mm:g} mm; points as "
        + {"linear": "G1 blocks", "bspline": "BSPLINE control points", "cspline": "CSPLINE points"}[mode],
    ]
    body = [
        "G17 G90 G710 G94",
        "SOFT G64",
        f"S{spec.spindle_rpm:g} M3",
        f"G0 X{_fmt(lead_in[0])} Y{_fmt(lead_in[1])} Z{z_safe:g}",
        f"G1 Z{_fmt(lead_in[2])} F{feed}",
        f"X{_fmt(first[0])}",
    ]
    if mode == "bspline":
        body.append("BSPLINE SD=3")
    elif mode == "cspline":
        body.append("CSPLINE BTAN ETAN")
    for i, p in enumerate(pts[1:]):
        body.append(("G1 " if mode == "linear" and i == 0 else "") + _xyz(p))
    body += [f"G1 X{_fmt(lead_out[0])}", f"Z{z_safe:g}", "M5", "M30"]
    numbered = [f"N{10 * (i + 1)} {text}" for i, text in enumerate(body)]
    return "\n".join(lines + numbered) + "\n"


def piece_spec(piece: str = "standard", **changes) -> TestPieceSpec:
    """The spec of test piece ``piece`` (one of :data:`PIECES`), with ``changes`` (e.g.
    ``tolerance_mm``, ``feed_mm_min``) applied."""
    if piece not in PIECES:
        raise ValueError(f"piece {piece!r}: choose one of {', '.join(PIECES)}")
    if piece == "paper":
        changes = {"max_step_mm": PAPER_MAX_STEP_MM, **changes}
    return TestPieceSpec(**changes)


def program_name(mode: str, piece: str = "standard") -> str:
    """``testpiece_<mode>.mpf`` (standard piece) or ``testpiece_<piece>_<mode>.mpf``."""
    return f"testpiece_{mode}.mpf" if piece == "standard" else f"testpiece_{piece}_{mode}.mpf"


def write_programs(out_dir: Path, spec: TestPieceSpec, modes, command: str, version: str,
                   piece: str = "standard") -> list[Path]:
    """Make the test piece and write :func:`program_name` (mode, piece) for every mode into
    ``out_dir`` (atomically, as Latin-1 bytes: :func:`controller.io.atomic_write_bytes`).
    ``piece`` names the files only; ``spec`` (:func:`piece_spec`) makes the points."""
    cam = make_testpiece(spec)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for mode in modes:
        target = out_dir / program_name(mode, piece)
        atomic_write_bytes(target, program_text(cam, mode, command, version).encode("latin-1"))
        written.append(target)
    return written
