"""Corner rounding G641/G642/G645 (controller.path.blend): analytic cases, exclusions, properties."""

from __future__ import annotations

import math
import re
from importlib import resources

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.interpolate import BSpline
from scipy.optimize import minimize_scalar

from controller.errors import MachineConfigError
from controller.nc import read_program
from controller.nc.blocks import PathMode
from controller.path import PathSettings, build_path
from controller.path.blend import (
    BLEND_KIND_CODE, DEFAULT_RATIO, KNOTS, MAX_TURN_RAD, plan_blend, zhao_control_points,
)
from controller.path.elements import CurveSegment
from controller.path.piecewise import PiecewiseCurve
from controller.path.error import interpolation_error
from tests.support.blocks import BlockMaker
from machine_models import load_machine

BLEND = BLEND_KIND_CODE  # kind code of a blend element ("blend")


def path_of(text: str, dialect: str = "sinumerik", **settings):
    prog = read_program("t.mpf" if dialect == "sinumerik" else "t.ngc", text=text, dialect=dialect)
    return build_path(prog.blocks, PathSettings(**settings)), prog


def blend_elements(path) -> np.ndarray:
    return np.flatnonzero(path.element_table.kind_code == BLEND)


def distance_to_point(path, lo: float, hi: float, point) -> float:
    """min over s in [lo, hi] of |r(s) - point|: dense samples, then Brent on the bracket."""
    p = np.asarray(point, float)
    s = np.linspace(lo, hi, 4001)
    d = np.linalg.norm(path.evaluate(s, 0)[0] - p, axis=1)
    i = int(np.argmin(d))
    a, b = s[max(i - 1, 0)], s[min(i + 1, len(s) - 1)]
    res = minimize_scalar(lambda x: np.linalg.norm(path.evaluate(np.array([x]), 0)[0][0] - p),
                          bounds=(a, b), method="bounded", options={"xatol": 1e-13})
    return float(min(res.fun, d[i]))


def blend_length(corner, m1, m2, d2, ratio=DEFAULT_RATIO) -> float:
    """Arc length of the Zhao blend by adaptive quadrature of scipy's BSpline (independent of vcnc)."""
    spl = BSpline(KNOTS, zhao_control_points(corner, m1, m2, d2, ratio), 3).derivative()
    return sum(quad(lambda u: float(np.linalg.norm(spl(u))), a, b, epsabs=1e-15, epsrel=1e-13)[0]
               for a, b in ((0.0, 0.5), (0.5, 1.0)))


def test_zhao_control_points_for_many_corners_are_those_of_each_corner():
    rng = np.random.default_rng(2)
    corner, m1, m2 = rng.normal(size=(3, 6, 3))
    m1 /= np.linalg.norm(m1, axis=1)[:, None]
    m2 /= np.linalg.norm(m2, axis=1)[:, None]
    d2, ratio = rng.uniform(0.01, 1.0, (6, 1)), rng.uniform(0.1, 0.5, (6, 1))
    many = zhao_control_points(corner, m1, m2, d2, ratio)
    assert many.shape == (6, 5, 3)
    for k in range(6):
        one = zhao_control_points(corner[k], m1[k], m2[k], float(d2[k, 0]), float(ratio[k, 0]))
        np.testing.assert_array_equal(many[k], one)
        # P0, P1, P2 on the line in and P2, P3, P4 on the line out, P2 the corner
        np.testing.assert_allclose(one[2], corner[k])
        np.testing.assert_allclose(one[:2], corner[k] - np.outer([(1 + ratio[k, 0]) * d2[k, 0], d2[k, 0]], m1[k]))
        np.testing.assert_allclose(one[3:], corner[k] + np.outer([d2[k, 0], (1 + ratio[k, 0]) * d2[k, 0]], m2[k]))


# --- the analytic 90° corner ------------------------------------------------------------------

SQUARE_CORNER = "G642 CTOL=0.025 G1 X10 F1000\nY10\nM30"


def test_g642_right_angle_deviation_is_the_tolerance():
    path, _ = path_of(SQUARE_CORNER)
    (e,) = blend_elements(path)
    s0, s1 = path.element_table.s_start_mm[e], path.element_table.s_start_mm[e] + path.element_table.length_mm[e]
    assert distance_to_point(path, s0, s1, (10, 0, 0)) == pytest.approx(0.025, abs=1e-9)
    # the whole path: the corner is the point of the CAM polyline farthest from the path
    er = interpolation_error(path, step_mm=0.002)
    assert er.max_mm == pytest.approx(0.025, abs=1e-9)
    assert er.path_to_cam_max_mm < 0.025


def test_g642_right_angle_is_c1_and_curvature_continuous_with_zero_curvature_at_the_ends():
    path, _ = path_of(SQUARE_CORNER)
    (e,) = blend_elements(path)
    jt = path.joint_table
    assert len(jt.s_mm) == 2  # line | blend | line
    for j in (e - 1, e):
        assert jt.tangent_continuous[j] and jt.angle_rad[j] < 1e-12
        np.testing.assert_allclose(jt.curvature_in[j], 0.0, atol=1e-9)
        np.testing.assert_allclose(jt.curvature_out[j], 0.0, atol=1e-9)
    # positions meet, and sampling just across each joint shows no jump in T or K
    for s in jt.s_mm:
        pos, t, k = path.evaluate(np.array([s - 1e-7, s, s + 1e-7]), 2)
        assert np.abs(np.diff(pos, axis=0)).max() < 2e-7
        assert np.abs(np.diff(t, axis=0)).max() < 1e-4
        assert np.abs(np.diff(k, axis=0)).max() < 1e-2  # |Q| ~ 1e3 1/mm² times 1e-7 mm


def test_g642_right_angle_max_curvature_is_the_closed_form():
    eps, beta = 0.025, math.pi / 4
    path, _ = path_of(SQUARE_CORNER)
    (e,) = blend_elements(path)
    s0, length = path.element_table.s_start_mm[e], path.element_table.length_mm[e]
    s = np.linspace(s0, s0 + length, 20001)
    kappa = np.linalg.norm(path.evaluate(s, 2)[2], axis=1)
    mid = s0 + 0.5 * length  # symmetric blend: u = 1/2 is half its length
    kappa_mid = float(np.linalg.norm(path.evaluate(np.array([mid]), 2)[2]))
    expected = (2.0 / 3.0) * math.tan(beta) ** 2 / eps
    assert kappa_mid == pytest.approx(expected, rel=1e-6)
    assert kappa.max() <= kappa_mid * (1 + 1e-9)
    plan = plan_blend(path.blocks, 0, 1, path.settings)  # the plan states both closed forms
    assert plan.max_curvature_1_mm == pytest.approx(kappa_mid, rel=1e-6)
    assert plan.deviation_mm == pytest.approx(eps, rel=1e-12)
    assert abs(s[np.argmax(kappa)] - mid) < 2 * length / 20000


def test_blend_belongs_to_the_block_ending_at_the_corner():
    path, prog = path_of("G642 CTOL=0.025 G1 X10 F1000\nY10 F500\nM30")
    (e,) = blend_elements(path)
    corner_block = 0
    assert prog.blocks[corner_block].line == 1
    assert path.element_table.first_block[e] == path.element_table.last_block[e] == corner_block
    s0, length = path.element_table.s_start_mm[e], path.element_table.length_mm[e]
    s = np.linspace(s0, s0 + length, 50, endpoint=False)
    assert np.all(path.line_at(s) == 1) and np.all(path.block_at(s) == corner_block)
    assert np.all(path.feed_at(s) == pytest.approx(1000 / 60))
    # the next block begins where the blend ends; every element boundary is a sample
    assert path.block_s_mm[1] == pytest.approx(s0 + length, abs=1e-12)
    assert path.block_end_s_mm[0] == path.block_s_mm[1]
    samples = path.sample_s(0.7)
    for b in path.element_table.s_start_mm:
        assert np.min(np.abs(samples - b)) == 0.0
    assert path.elements[e].first_block == corner_block and path.elements[e].kind == "blend"


def test_path_length_shrinks_by_the_analytic_amount():
    eps, beta = 0.025, math.pi / 4
    d2 = 2 * eps / math.sin(beta)
    trim = (1 + DEFAULT_RATIO) * d2
    path, prog = path_of(SQUARE_CORNER)
    plain = build_path(prog.blocks, PathSettings(rounding=False))
    assert plain.length_mm == pytest.approx(20.0, abs=1e-12)
    arc = blend_length((10, 0, 0), (1, 0, 0), (0, 1, 0), d2)
    assert plain.length_mm - path.length_mm == pytest.approx(2 * trim - arc, abs=1e-10)
    (e,) = blend_elements(path)
    assert path.element_table.length_mm[e] == pytest.approx(arc, abs=1e-11)
    np.testing.assert_allclose(path.evaluate(np.array([path.element_table.s_start_mm[e]]), 0)[0][0],
                               (10 - trim, 0, 0), atol=1e-12)


def test_rounding_off_is_g64():
    path, _ = path_of(SQUARE_CORNER, rounding=False)
    assert blend_elements(path).size == 0
    assert not path.joint_table.tangent_continuous[0]


# --- G641, the length limit, G645, other dialects -------------------------------------------

def test_g641_blend_starts_adis_before_the_corner():
    path, _ = path_of("G641 ADIS=0.5 G1 X10 F1000\nY10\nM30")
    (e,) = blend_elements(path)
    s0, length = path.element_table.s_start_mm[e], path.element_table.length_mm[e]
    assert s0 == pytest.approx(9.5, abs=1e-12)
    np.testing.assert_allclose(path.evaluate(np.array([s0]), 0)[0][0], (9.5, 0, 0), atol=1e-12)
    np.testing.assert_allclose(path.evaluate(np.array([s0 + length]), 0)[0][0], (10, 0.5, 0), atol=1e-12)
    d2 = 0.5 / (1 + DEFAULT_RATIO)
    assert distance_to_point(path, s0, s0 + length, (10, 0, 0)) == pytest.approx(
        0.5 * d2 * math.sin(math.pi / 4), abs=1e-9)


def test_g641_without_adis_uses_the_tolerance_like_g642():
    a, _ = path_of("G641 G1 X10 F1000\nY10\nM30", rounding_tolerance_mm=0.02)
    b, _ = path_of("G642 G1 X10 F1000\nY10\nM30", rounding_tolerance_mm=0.02)
    assert a.length_mm == pytest.approx(b.length_mm, abs=1e-12)
    (e,) = blend_elements(a)
    s0, s1 = a.element_table.s_start_mm[e], a.element_table.s_start_mm[e] + a.element_table.length_mm[e]
    assert distance_to_point(a, s0, s1, (10, 0, 0)) == pytest.approx(0.02, abs=1e-9)


@pytest.mark.parametrize("text", ["G641 ADIS=0 G1 X10 F1000\nY10\nM30", "G642 CTOL=0 G1 X10 F1000\nY10\nM30"])
def test_zero_adis_or_ctol_is_no_rounding(text):
    path, _ = path_of(text)
    assert blend_elements(path).size == 0


def test_length_limit_shrinks_the_blend_and_blends_never_overlap():
    """G641 (G642 rounds such a chain of limited corners with one curve: next test)."""
    eps, beta = 0.1, math.pi / 4  # ADIS = (1 + r)·2ε/sin β: d2 = 0.283 mm would need 0.354 mm of each line
    adis = (1 + DEFAULT_RATIO) * 2 * eps / math.sin(beta)
    path, prog = path_of(f"G641 ADIS={adis:.6f} G1 X5 F1000\nY0.4\nX0\nM30")
    blends = blend_elements(path)
    assert len(blends) == 2
    d2 = 0.4 / (2 * (1 + DEFAULT_RATIO))  # half of the 0.4 mm line each
    assert d2 < 2 * eps / math.sin(beta)
    # the middle line is used up exactly: line | blend | blend | line, all tangent
    np.testing.assert_array_equal(path.element_table.kind_code, [0, BLEND, BLEND, 0])
    assert np.all(path.element_table.length_mm > 0) and np.all(path.joint_table.tangent_continuous)
    starts, lengths = path.element_table.s_start_mm, path.element_table.length_mm
    np.testing.assert_allclose(starts[1:], (starts + lengths)[:-1], atol=1e-12)
    for e, corner in zip(blends, [(5, 0, 0), (5, 0.4, 0)]):
        dev = distance_to_point(path, starts[e], starts[e] + lengths[e], corner)
        assert dev == pytest.approx(0.5 * d2 * math.sin(beta), abs=1e-9) and dev < eps
    # the two blends meet at the middle of the short line
    np.testing.assert_allclose(path.evaluate(np.array([starts[2]]), 0)[0][0], (5, 0.2, 0), atol=1e-12)
    assert interpolation_error(path, step_mm=0.002).max_mm <= eps
    # the middle block owns the second blend only (its line is gone)
    assert path.element_table.first_block[2] == 1 and path.block_s_mm[1] == pytest.approx(starts[2])


@pytest.mark.parametrize("text,dialect,eps", [
    ("G645 CTOL=0.03 G1 X10 F1000\nY10\nM30", "sinumerik", 0.03),
    ("CYCLE832(0.04, 1)\nG1 X10 F1000\nY10\nM30", "sinumerik", 0.04),
    ("G21 G64 P0.05\nG1 X10 F1000\nY10\nM2", "linuxcnc", 0.05),
    ("G642 G1 X10 F1000\nY10\nM30", "sinumerik", 0.01),  # machine tolerance (PathSettings default)
])
def test_tolerance_modes_and_dialects(text, dialect, eps):
    path, prog = path_of(text, dialect)
    assert prog.blocks[-2].modal.path_mode in (PathMode.ROUND_TOLERANCE, PathMode.ROUND_TANGENT)
    (e,) = blend_elements(path)
    s0, s1 = path.element_table.s_start_mm[e], path.element_table.s_start_mm[e] + path.element_table.length_mm[e]
    assert distance_to_point(path, s0, s1, (10, 0, 0)) == pytest.approx(eps, abs=1e-9)


# --- corners that are not rounded ---------------------------------------------------------------

@pytest.mark.parametrize("text", [
    "G642 G1 X10 F1000\nX20\nM30",  # collinear
    "G642 G1 X10 F1000\nX20 Y0.005\nM30",  # 5e-4 rad: below the tangent tolerance
    "G60 G1 X10 F1000\nY10\nM30",  # modal exact stop on the corner block
    "G642 G1 X10 F1000\nG9 Y10\nX0\nM30",  # G9 on the block ending at the second corner ...
    "G642 G1 G9 X10 F1000\nY10\nM30",  # ... and on the first
    "G642 G1 X10 F1000\nG2 X20 Y0 CR=5\nM30",  # line -> arc
    "G642 G3 X10 Y0 CR=5 F1000\nG1 X20\nM30",  # arc -> line
    "G642 G0 X10\nG1 Y10 F1000\nM30",  # rapid -> feed
    "G642 G0 X10\nY10\nM30",  # rapid -> rapid (ADISPOS/CTOLG0 not simulated)
    "G642 G1 X10 F1000\nM0\nY10\nM30",  # programmed stop
    "G642 G1 X10 F1000\nG4 F1\nY10\nM30",  # dwell
    "G642 G1 X10 F1000\nX0\nM30",  # reversal
    "G642 G1 X10 F1000\nBSPLINE X20 Y5\nX30 Y0\nM30",  # spline neighbour
])
def test_corners_without_blend(text):
    path, prog = path_of(text)
    if "G9 Y10" in text:  # the first corner (G642, no stop) is rounded, the second not
        assert len(blend_elements(path)) == 1
        assert path.element_table.first_block[blend_elements(path)[0]] == 0
        return
    assert blend_elements(path).size == 0 or "BSPLINE" in text
    plain = build_path(prog.blocks, PathSettings(rounding=False))
    assert path.length_mm == plain.length_mm
    np.testing.assert_array_equal(path.element_table.kind_code, plain.element_table.kind_code)


def test_zero_length_block_at_the_corner_is_skipped_unless_it_stops():
    m = BlockMaker(feed_mm_s=20.0)
    m.set_modal(path_mode=PathMode.ROUND_TOLERANCE, contour_tolerance_mm=0.02)
    m.line((10, 0, 0))
    m.line((10, 0, 0))  # zero length
    m.line((10, 10, 0))
    path = build_path(m.blocks)
    (e,) = blend_elements(path)
    assert path.element_table.first_block[e] == 0
    assert path.block_s_mm[1] == path.block_end_s_mm[1] == path.block_s_mm[2]
    m = BlockMaker(feed_mm_s=20.0)
    m.set_modal(path_mode=PathMode.ROUND_TOLERANCE, contour_tolerance_mm=0.02)
    m.line((10, 0, 0))
    m.line((10, 0, 0), exact_stop=True)
    m.line((10, 10, 0))
    assert blend_elements(build_path(m.blocks)).size == 0


def test_near_reversal_limit():
    for turn, rounded in ((MAX_TURN_RAD - 1e-4, True), (MAX_TURN_RAD + 1e-4, False)):
        m = BlockMaker(feed_mm_s=20.0)
        m.set_modal(path_mode=PathMode.ROUND_TOLERANCE, contour_tolerance_mm=0.01)
        m.line((10, 0, 0))
        m.line((10 + 5 * math.cos(turn), 5 * math.sin(turn), 0))
        path = build_path(m.blocks)
        assert (blend_elements(path).size == 1) == rounded
        if rounded:  # a hairpin of 4 nm radius, 10 µm from the corner
            (e,) = blend_elements(path)
            s0, length = path.element_table.s_start_mm[e], path.element_table.length_mm[e]
            assert distance_to_point(path, s0, s0 + length, (10, 0, 0)) == pytest.approx(0.01, abs=1e-9)


# --- settings and the machine key -------------------------------------------------------------

def test_machine_key_rounding_tolerance(tmp_path):
    m = load_machine("kx10")
    assert m.controller.rounding_tolerance_mm == 0.01
    assert PathSettings.from_machine(m).rounding_tolerance_mm == 0.01
    assert PathSettings.from_machine(m).rounding
    wide = load_machine("kx10", ["controller.rounding_tolerance_mm=0.04"])
    path = build_path(read_program("t.mpf", text="G642 G1 X10 F1000\nY10\nM30", dialect="sinumerik").blocks,
                      wide)
    (e,) = blend_elements(path)
    s0, length = path.element_table.s_start_mm[e], path.element_table.length_mm[e]
    assert distance_to_point(path, s0, s0 + length, (10, 0, 0)) == pytest.approx(0.04, abs=1e-9)
    for bad in ("0", "-0.01", "nan"):
        with pytest.raises(MachineConfigError, match="rounding_tolerance_mm"):
            load_machine("kx10", [f"controller.rounding_tolerance_mm={bad}"])
    # optional in a machine file: absent, it takes the documented default
    kx10 = resources.files("machine_models").joinpath("kx10.toml").read_text(encoding="utf-8")
    assert re.search(r"^rounding_tolerance_mm = 0\.01$", kx10, flags=re.M)
    minimal = tmp_path / "minimal.toml"
    minimal.write_text(re.sub(r"^rounding_tolerance_mm = .*$", "", kx10, flags=re.M), encoding="utf-8")
    assert load_machine(minimal).controller.rounding_tolerance_mm == 0.01


def test_settings_validation():
    with pytest.raises(MachineConfigError):
        PathSettings(rounding_tolerance_mm=0.0)
    with pytest.raises(MachineConfigError):
        PathSettings(rounding_tolerance_mm=float("nan"))


# --- evaluation: all blends in one batch -------------------------------------------------------

def test_blends_are_evaluated_in_one_batch_with_the_per_element_numbers():
    """Blends, a BSPLINE and arcs on one path, unsorted s: the batched evaluation gives exactly the
    numbers of evaluating each curve element on its own, and matches a blend built on its own
    (own curve and arc-length table) to the table's tolerance."""
    text = ("G642 CTOL=0.05 G1 X10 F1000\nY10\nX0 Y12\nG2 X-4 Y8 CR=4\nG1 X-4 Y0\nX-8 Y3\n"
            "BSPLINE X-12 Y5\nX-14 Y0\nX-16 Y4\nG1 X-20 Y4\nY-2\nX-14 Y-3\nM30")
    path, _ = path_of(text)
    geo, t = path.geometry, path.element_table
    blends = blend_elements(path)
    assert len(blends) == 5 and len(geo._batches) == 2  # one batch of blends, one for the BSPLINE
    assert [k for k in t.kind_code if k > 1] == [BLEND] * 3 + [2] + [BLEND] * 2  # BSPLINE: "bspline"
    rng = np.random.default_rng(3)
    s = rng.permutation(np.concatenate([rng.uniform(0, path.length_mm, 3000), t.s_start_mm, [path.length_mm]]))
    got = path.evaluate(s, 3)
    e = path.element_at(s)
    local = np.clip(s - t.s_start_mm[e], 0.0, t.length_mm[e])
    for el in np.flatnonzero(geo.family == 2):
        pts = np.flatnonzero(e == el)
        ref = geo.curves[geo.member[el]].evaluate(local[pts], 3)
        for k in range(4):
            np.testing.assert_array_equal(got[k][pts], ref[k])
    # against one blend as its own curve (own PiecewiseCurve, own table): same geometry
    el = blends[1]
    b = plan_blend(path.blocks, int(t.first_block[el]), int(t.first_block[el]) + 1, path.settings)
    ctrl = zhao_control_points(b.corner_mm, b.direction_in, b.direction_out, b.d2_mm)
    own = CurveSegment(PiecewiseCurve.from_bspline(KNOTS, ctrl, 3), 0.0, 1.0)
    assert own.length_mm == pytest.approx(t.length_mm[el], abs=1e-12)
    sl = np.linspace(0.0, t.length_mm[el], 101)[:-1]  # the end is the next element's
    for x, y in zip(path.evaluate(t.s_start_mm[el] + sl, 3), own.evaluate(sl, 3)):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-10 * np.abs(y).max())


# --- property: random polylines ------------------------------------------------------------------

@st.composite
def polylines(draw):
    """A start and 2-7 G1 moves with random lengths and turns (below 170°), planar or not."""
    n = draw(st.integers(2, 7))
    lengths = draw(st.lists(st.floats(0.01, 20.0), min_size=n, max_size=n))
    turns = draw(st.lists(st.floats(0.0, math.radians(170)), min_size=n - 1, max_size=n - 1))
    planar = draw(st.booleans())
    rolls = draw(st.lists(st.floats(0.0, 2 * math.pi), min_size=n - 1, max_size=n - 1))
    d = np.array([1.0, 0.0, 0.0])
    pts = [np.zeros(3)]
    for i in range(n):
        if i:
            # rotate d by turns[i-1] about an axis normal to d (rolled about d when not planar)
            a = np.cross(d, [0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.cross(d, [1.0, 0.0, 0.0])
            a /= np.linalg.norm(a)
            if not planar:
                b = np.cross(d, a)
                a = math.cos(rolls[i - 1]) * a + math.sin(rolls[i - 1]) * b
            n_ax = np.cross(a, d)
            n_ax /= np.linalg.norm(n_ax)
            d = math.cos(turns[i - 1]) * d + math.sin(turns[i - 1]) * np.cross(n_ax, d)
            d /= np.linalg.norm(d)
        pts.append(pts[-1] + lengths[i] * d)
    return np.array(pts)


def segment_distance(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (N,) of points q (N, 3) to the polyline with segments a[i]-b[i] (exact)."""
    ab = b - a
    t = np.einsum("nij,ij->ni", q[:, None, :] - a[None], ab) / np.einsum("ij,ij->i", ab, ab)
    foot = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return np.linalg.norm(q[:, None, :] - foot, axis=2).min(axis=1)


def span_groups(path) -> list[tuple[int, int]]:
    """(first, last) element of each G642 curve over several blocks (SpanSegments of one curve)."""
    from controller.path.blend import SpanSegment

    geo, groups = path.geometry, []
    for e in blend_elements(path):
        seg = geo.curves[geo.member[e]]
        if isinstance(seg, SpanSegment):
            if groups and groups[-1][2] is seg.curve and groups[-1][1] == e - 1:
                groups[-1][1] = e
            else:
                groups.append([e, e, seg.curve])
    return [(f, l) for f, l, _ in groups]


def hausdorff_to_polyline(path, pts: np.ndarray) -> float:
    """Two-sided distance of the path from the polyline, independent of controller.path.error.

    path -> polyline: dense samples (4001 per blend), exact distances to the segments.
    polyline -> path: the points of the polyline off the path are the legs cut off by the
    blends; their distance to the blend is sampled (4001 per blend) and every sampled value
    that could exceed the bound is refined by Brent's method (the sampled value is an upper
    bound of the exact one).
    """
    a, b = pts[:-1], pts[1:]
    worst = 0.0
    s = path.sample_s(0.05)
    worst = max(worst, float(segment_distance(path.evaluate(s, 0)[0], a, b).max()))
    t = path.element_table
    spans = span_groups(path)
    for first, last in spans:  # a curve over several blocks: its legs are the blocks' lines it replaces
        s0, s1 = t.s_start_mm[first], t.s_start_mm[last] + t.length_mm[last]
        sb = np.linspace(s0, s1, 4001)
        curve = path.evaluate(sb, 0)[0]
        worst = max(worst, float(segment_distance(curve, a, b).max()))
        vertices = np.vstack([curve[:1], pts[t.first_block[first] + 1 : t.first_block[last] + 1], curve[-1:]])
        legs = np.concatenate([p + np.linspace(0, 1, 21)[:-1, None] * (q - p) for p, q in zip(vertices[:-1], vertices[1:])]
                              + [vertices[-1:]])
        sampled = np.linalg.norm(legs[:, None, :] - curve[None], axis=2).min(axis=1)
        for q, d in zip(legs, sampled):
            if d > worst:
                d = distance_to_point(path, s0, s1, q)
            worst = max(worst, d)
    in_span = {e for first, last in spans for e in range(first, last + 1)}
    for e in blend_elements(path):
        if e in in_span:
            continue
        s0, length = t.s_start_mm[e], t.length_mm[e]
        sb = np.linspace(s0, s0 + length, 4001)
        curve = path.evaluate(sb, 0)[0]
        worst = max(worst, float(segment_distance(curve, a, b).max()))
        corner = pts[t.first_block[e] + 1]
        legs = np.concatenate([curve[0] + np.linspace(0, 1, 21)[:, None] * (corner - curve[0]),
                               corner + np.linspace(0, 1, 21)[1:, None] * (curve[-1] - corner)])
        sampled = np.linalg.norm(legs[:, None, :] - curve[None], axis=2).min(axis=1)
        for q, d in zip(legs, sampled):
            if d > worst:
                d = distance_to_point(path, s0, s0 + length, q)
            worst = max(worst, d)
    return worst


@given(polylines(), st.floats(0.001, 0.5), st.sampled_from([PathMode.ROUND_TOLERANCE, PathMode.ROUND_TANGENT]))
def test_blended_polyline_stays_within_the_tolerance_and_tangent_continuous(pts, eps, mode):
    m = BlockMaker(start_mm=pts[0], feed_mm_s=50.0)
    m.set_modal(path_mode=mode, contour_tolerance_mm=eps)
    for p in pts[1:]:
        m.line(p)
    path = build_path(m.blocks)
    plain = build_path(m.blocks, PathSettings(rounding=False))
    # a turn within rounding of the tangent tolerance may flip on the trimmed line: not a case
    assume(np.all(np.abs(plain.joint_table.angle_rad - PathSettings().tangent_tolerance_rad) > 1e-9))
    corners = int(np.sum(~plain.joint_table.tangent_continuous))
    # every corner is rounded: by its own blend, or inside a curve over several blocks (one
    # element per block, so a curve over k + 1 blocks rounds k corners)
    spans = span_groups(path)
    assert len(blend_elements(path)) - len(spans) == corners
    assert np.all(path.joint_table.tangent_continuous)
    assert np.all(path.element_table.length_mm > 0)
    assert hausdorff_to_polyline(path, pts) <= eps + 1e-9
    assert path.length_mm <= plain.length_mm + 1e-9
    np.testing.assert_allclose(path.evaluate(np.array([path.length_mm]), 0)[0][0], pts[-1], atol=1e-9)


# --- end to end: the controller loop ------------------------------------------------------------

def square(mode: str, side: float = 20.0, feed: float = 3000.0) -> str:
    return f"G90 G0 X0 Y0 Z0\n{mode} G1 X{side:g} F{feed:g}\nY{side:g}\nX0\nY0\nX{side:g}\nM30"


@pytest.fixture(scope="module")
def square_runs():
    from controller.simulate import simulate

    def run(mode):
        return simulate(read_program("t.mpf", text=square(mode), dialect="sinumerik"), "kx10").metrics

    return {mode: run(mode) for mode in ("G60", "G64", "G642 CTOL=0.025", "G642 CTOL=1")}


def test_square_in_g642_within_tolerance_and_limits(square_runs):
    for mode, eps in (("G642 CTOL=0.025", 0.025), ("G642 CTOL=1", 1.0)):
        m = square_runs[mode]
        assert m["limit_violations"] == 0, m["violations"]
        assert m["max_er_error_mm"] <= eps + 1e-9
        assert m["max_er_error_mm"] == pytest.approx(eps, rel=1e-6)
        assert m["slowest_zones"][0]["binding_limit"] != "knee"


def test_square_in_g642_with_a_wide_tolerance_is_faster_than_g64_and_g60(square_runs):
    """With CTOL = 1 mm the corners are passed at ~33 mm/s (centripetal jerk) instead of 7.2 mm/s
    (knee rule, G64) or 0 (G60).  Tight tolerances are slower than G64 on kx10: a 90° blend at
    ε = 25 µm allows only ~1.6 mm/s under the axis jerk limit (see the README)."""
    fast = square_runs["G642 CTOL=1"]["cycle_time_s"]
    assert fast < square_runs["G64"]["cycle_time_s"]
    assert fast < square_runs["G60"]["cycle_time_s"]
    assert square_runs["G642 CTOL=1"]["path_length_mm"] < square_runs["G64"]["path_length_mm"]
