"""The compressor COMPON/COMPCURV/COMPCAD (controller.path.compressor): analytic cases, the run
rules, NC line ownership, and a hypothesis property (every programmed point within the tolerance)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings as hyp_settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from controller.errors import MachineConfigError
from controller.nc import read_program
from controller.nc.blocks import Compressor
from controller.path import PathSettings, build_path, interpolation_error
from controller.path.compressor import MODE_SPLINE, chord_parameters, fit_run
from controller.path.settings import CompressorSettings
from machine_models import load_machine

TOL_MM = 0.01  # the default compress_pos_tol_mm (PathSettings() and kx10)


def program(points, mode: str = "COMPCAD", head: str = "G90 G64 F3000", feeds=None) -> str:
    """A G0 to points[0] (block 0), then G1 blocks through the other ``points`` (N, 2 or 3) under
    ``mode`` (blocks 1 ...; the head and mode lines make no block)."""
    pts = np.asarray(points, float)
    if pts.shape[1] == 2:
        pts = np.c_[pts, np.zeros(len(pts))]
    lines = [head, mode]
    for i, (x, y, z) in enumerate(pts):
        f = f" F{feeds[i]:g}" if feeds is not None else ""
        lines.append(f"G{0 if i == 0 else 1} X{x:.6f} Y{y:.6f} Z{z:.6f}{f}")
    lines.append("M30")
    return "\n".join(lines)


def path_of(text: str, **kw):
    prog = read_program("t.mpf", text=text)
    return build_path(prog.blocks, PathSettings(**kw)), prog


def kinds(path) -> list[str]:
    return [e.kind for e in path.elements]


def exact_distance(path, lo: float, hi: float, point) -> float:
    """min over s in [lo, hi] of |r(s) − point|: dense samples, then Brent on the bracket."""
    p = np.asarray(point, float)
    s = np.linspace(lo, hi, 2001)
    d = np.linalg.norm(path.evaluate(s, 0)[0] - p, axis=1)
    i = int(np.argmin(d))
    a, b = s[max(i - 1, 0)], s[min(i + 1, len(s) - 1)]
    res = minimize_scalar(lambda x: np.linalg.norm(path.evaluate(np.array([x]), 0)[0][0] - p),
                          bounds=(a, b), method="bounded", options={"xatol": 1e-12})
    return float(min(res.fun, d[i]))


def point_deviations(path, prog, first: int) -> np.ndarray:
    """Exact distance of each block end from block ``first`` on to the path near that block."""
    out = []
    for k, b in enumerate(prog.blocks[first:], first):
        if b.motion.name != "LINEAR":
            continue
        lo = path.block_s_mm[k]
        hi = path.block_end_s_mm[min(k + 1, len(prog.blocks) - 1)]
        out.append(exact_distance(path, max(lo - 1.0, 0.0), min(hi + 1.0, path.length_mm), b.end_mm))
    return np.array(out)


def circle_points(radius_mm: float, step_mm: float, turn_rad: float, centre=(0.0, 0.0)) -> np.ndarray:
    n = max(int(round(radius_mm * turn_rad / step_mm)), 2)
    th = np.linspace(0.0, turn_rad, n + 1)
    return np.c_[centre[0] + radius_mm * np.cos(th), centre[1] + radius_mm * np.sin(th)]


def test_collinear_blocks_compress_to_one_straight_element():
    rng = np.random.default_rng(3)
    x = 5.0 + np.cumsum(rng.uniform(0.05, 0.3, 40))
    path, prog = path_of(program(np.c_[x, np.zeros_like(x)]))
    assert kinds(path) == ["line", "compressed"]  # the G0, then the run as one element
    e = path.elements[1]
    assert e.first_block == 1 and e.last_block == len(prog.blocks) - 2  # every G1
    s = np.linspace(e.s_start_mm, e.s_end_mm, 3001)
    pos, tangent, curvature = path.evaluate(s, 2)[:3]
    assert np.abs(pos[:, 1:]).max() <= 1e-12 and np.abs(tangent - [1.0, 0.0, 0.0]).max() <= 1e-9
    assert np.abs(curvature).max() <= 1e-9
    programmed = prog.blocks[e.last_block].end_mm[0] - prog.blocks[e.first_block].start_mm[0]
    assert e.s_end_mm - e.s_start_mm == pytest.approx(programmed, abs=1e-9)  # a line's length


def test_polyline_of_a_circle_stays_within_tolerance_of_the_circle():
    """Points every 0.17 mm on a circle of R = 40 mm: the compressed curve is within the tolerance
    of the circle itself (distance | |r − c| − R |, exact), not only of the points."""
    radius = 40.0
    pts = circle_points(radius, 0.17, 1.5 * math.pi) + [0.0, 0.0]
    path, prog = path_of(program(pts))
    assert kinds(path)[1:] == ["compressed"]
    e = path.elements[1]
    s = np.linspace(e.s_start_mm, e.s_end_mm, 200_001)
    pos = path.evaluate(s, 0)[0]
    dist_to_circle = np.abs(np.hypot(pos[:, 0], pos[:, 1]) - radius)
    assert dist_to_circle.max() <= TOL_MM
    # the curve is far shorter-sagged than the chords (sag 0.17²/(8R) = 90 nm) and much smoother:
    k = np.linalg.norm(path.evaluate(s[::100], 2)[2], axis=1)
    assert np.abs(k - 1.0 / radius).max() < 0.5 / radius


@pytest.mark.parametrize("mode", ["COMPON", "COMPCURV", "COMPCAD"])
def test_every_programmed_point_within_tolerance_each_mode(mode):
    th = np.linspace(0.0, 2.0, 400)
    pts = np.c_[60.0 * np.cos(th), 60.0 * np.sin(th) + 4.0 * np.sin(5.0 * th), 2.0 * np.sin(3.0 * th)]
    path, prog = path_of(program(pts, mode))
    assert kinds(path)[1:] == ["compressed"]
    assert point_deviations(path, prog, 0).max() <= TOL_MM + 1e-9


@pytest.mark.parametrize("mode, continuity", [("COMPON", 1), ("COMPCURV", 2), ("COMPCAD", 2)])
def test_continuity_of_each_mode(mode, continuity):
    """COMPON is C1 (tangent continuous), COMPCURV and COMPCAD are C2: the derivatives of the curve
    agree on both sides of every inner breakpoint up to that order."""
    th = np.linspace(0.0, 3.0, 600)
    pts = np.c_[50.0 * np.cos(th), 30.0 * np.sin(th) + 3.0 * np.sin(7.0 * th)]
    path, prog = path_of(program(pts, mode))
    curve = path.geometry.curves[-1].curve
    degree, mult = MODE_SPLINE[Compressor[mode]]
    assert curve.degree == degree
    inner = curve.breaks_u[1:-1]
    assert inner.size > 0
    left = curve.derivatives(np.nextafter(inner, -np.inf), continuity)
    right = curve.derivatives(inner, continuity)
    for k in range(continuity + 1):
        scale = 1.0 + np.abs(right[k]).max()
        assert np.abs(left[k] - right[k]).max() <= 1e-7 * scale, k
    if mode == "COMPON":  # C1 only: the second derivative jumps somewhere
        d2 = curve.derivatives(np.nextafter(inner, -np.inf), 2)[2] - curve.derivatives(inner, 2)[2]
        assert np.abs(d2).max() > 1e-6


def test_a_corner_above_the_corner_angle_survives():
    """Two circle arcs of 0.2 mm chords meeting at 90°: the compressor keeps the corner (the path
    passes exactly through it and turns there by 90°); a 20° turn (below 36°) is smoothed over."""
    a = circle_points(30.0, 0.2, 0.6, centre=(-30.0, 0.0))  # from (0, 0) upwards and left
    a = a - a[0] + [10.0, 0.0]
    d = np.diff(a[-2:], axis=0)[0]
    rot = np.array([[0.0, 1.0], [-1.0, 0.0]])  # the second run turns 90° clockwise
    b = a[-1] + np.cumsum(np.tile(rot @ d, (50, 1)), axis=0)
    pts = np.vstack([a, b])
    path, prog = path_of(program(pts))
    assert kinds(path)[1:] == ["compressed", "compressed"]
    j = path.joints[-1]
    assert j.angle_rad == pytest.approx(math.pi / 2, abs=0.02)
    corner = np.r_[a[-1], 0.0]
    np.testing.assert_allclose(path.evaluate(np.array([j.s_mm]), 0)[0][0], corner, atol=1e-12)
    # the same with a 20° turn: one curve, no joint left
    rot20 = np.array([[math.cos(-0.35), -math.sin(-0.35)], [math.sin(-0.35), math.cos(-0.35)]])
    b20 = a[-1] + np.cumsum(np.tile(rot20 @ d, (50, 1)), axis=0)
    path20, prog20 = path_of(program(np.vstack([a, b20]), head="G90 G64 F3000 CTOL=0.05"))
    assert kinds(path20)[1:] == ["compressed"]
    assert point_deviations(path20, prog20, 0).max() <= 0.05 + 1e-9


def test_compof_stops_compressing():
    x = 5.0 + 0.2 * np.arange(1, 31)
    pts = np.c_[x, 0.01 * x**2]
    lines = program(pts).splitlines()
    lines.insert(3 + 15, "COMPOF")  # after the 15th G1
    path, prog = path_of("\n".join(lines))
    assert kinds(path) == ["line", "compressed"] + ["line"] * 14
    e = path.elements[1]
    assert prog.blocks[e.last_block].line == 3 + 15  # the last G1 before COMPOF (NC lines from 1)


def test_feed_change_long_block_and_other_motion_break_the_run():
    x = 5.0 + 0.2 * np.arange(1, 41)
    pts = np.c_[x, 0.01 * x**2]
    feeds = [3000] * 21 + [1500] * 19
    path, prog = path_of(program(pts, feeds=feeds))
    assert kinds(path) == ["line", "compressed", "compressed"]
    assert {prog.blocks[b].feed_mm_s for b in range(path.elements[2].first_block, path.elements[2].last_block + 1)} \
        == {25.0}
    # a block longer than max_block_length_mm stays a line between two runs
    far = np.vstack([pts[:20], pts[20:] + [30.0, 0.0]])
    path, prog = path_of(program(far))
    assert kinds(path) == ["line", "compressed", "line", "compressed"]
    # a G2 in the middle
    text = program(pts).splitlines()
    text.insert(3 + 20, f"G2 X{pts[20, 0] + 2:.6f} Y{pts[20, 1]:.6f} I1 J0")  # after the G1 to pts[20]
    path, prog = path_of("\n".join(text))
    assert "arc" in kinds(path) and kinds(path).count("compressed") == 2


def test_nc_lines_are_kept():
    """Each block of a run owns the curve from near its start point to near its end point: the
    path names its NC line there, and the block's end point is within the tolerance of the path
    at the s where the block ends."""
    th = np.linspace(0.0, 1.5, 300)
    pts = np.c_[40.0 * np.cos(th), 40.0 * np.sin(th)]
    path, prog = path_of(program(pts))
    run = path.elements[1]
    blocks = range(run.first_block, run.last_block + 1)
    ends = np.array([path.block_end_s_mm[k] for k in blocks])
    starts = np.array([path.block_s_mm[k] for k in blocks])
    assert (ends > starts).all() and np.all(starts[1:] == ends[:-1])
    mids = 0.5 * (starts + ends)
    np.testing.assert_array_equal(path.line_at(mids), [prog.blocks[k].line for k in blocks])
    at_end = path.evaluate(ends, 0)[0]
    programmed = np.array([prog.blocks[k].end_mm for k in blocks])
    assert np.linalg.norm(at_end - programmed, axis=1).max() <= TOL_MM + 1e-12


def test_a_long_block_inside_a_run_is_followed_within_tolerance():
    """A 5 mm block among 1 mm chords (a lead-in): the curve stays within the tolerance of the
    whole polyline, not only of its points (the fit also checks the curve between them)."""
    x = np.r_[0.0, 5.0, 5.0 + np.cumsum(np.full(30, 0.98))]
    pts = np.c_[x, np.zeros_like(x), np.where(x > 5.0, 0.17 * (x - 5.0) + 0.002 * (x - 5.0) ** 2, 0.0)]
    path, prog = path_of(program(pts))
    assert "compressed" in kinds(path)
    assert interpolation_error(path).max_mm <= TOL_MM + 1e-9


def test_zero_length_blocks_inside_a_run_keep_their_place():
    x = 5.0 + 0.2 * np.arange(1, 21)
    pts = np.c_[x, 0.02 * x**2]
    pts = np.insert(pts, 10, pts[9], axis=0)  # the G1 to pts[10] goes nowhere
    path, prog = path_of(program(pts))
    assert kinds(path) == ["line", "compressed"]
    k = 10  # its block
    assert path.block_s_mm[k] == path.block_end_s_mm[k] == path.block_end_s_mm[k - 1]


def test_ctol_and_cycle832_set_the_tolerance():
    th = np.linspace(0.0, 2.0, 300)
    pts = np.c_[50.0 * np.cos(th), 50.0 * np.sin(th) + 2.0 * np.sin(9.0 * th)]
    loose, _ = path_of(program(pts, head="G90 G64 F3000 CTOL=0.05"))
    tight, prog = path_of(program(pts, head="G90 G64 F3000 CTOL=0.001"))
    assert len(tight.geometry.curves[-1].curve.breaks_u) > len(loose.geometry.curves[-1].curve.breaks_u)
    assert point_deviations(tight, prog, 0).max() <= 0.001 + 1e-9
    c832, prog832 = path_of(program(pts, mode="CYCLE832(0.002,1)", head="G90 F3000"))
    assert kinds(c832)[1:] == ["compressed"] and point_deviations(c832, prog832, 0).max() <= 0.002 + 1e-9


def test_without_a_compressor_nothing_changes():
    th = np.linspace(0.0, 1.0, 50)
    pts = np.c_[40.0 * np.cos(th), 40.0 * np.sin(th)]
    path, _ = path_of(program(pts, mode="COMPOF"))
    assert set(kinds(path)) == {"line"}


def test_fit_run_direct():
    """fit_run on exact data: a parabola's points; the end points are interpolated exactly and the
    returned deviation is the largest |C(t_i) − Q_i| (recomputed here)."""
    x = np.linspace(0.0, 10.0, 101)
    pts = np.c_[x, 0.05 * x**2, np.zeros_like(x)]
    curve, t, dev = fit_run(pts, Compressor.COMPCAD, 1e-4)
    np.testing.assert_allclose(t, chord_parameters(pts), rtol=1e-14, atol=1e-14)  # summed with the block middles
    c = curve.derivatives(t, 0)[0]
    np.testing.assert_allclose(c[[0, -1]], pts[[0, -1]], atol=1e-12)
    assert np.linalg.norm(c - pts, axis=1).max() == pytest.approx(dev, rel=1e-9) and dev <= 1e-4


def test_machine_keys():
    m = load_machine("kx10")
    s = PathSettings.from_machine(m).compressor
    assert s == CompressorSettings(pos_tol_mm=m.controller.compress_pos_tol_mm,
                                   corner_angle_rad=math.radians(m.compressor.corner_angle_deg),
                                   max_block_length_mm=m.compressor.max_block_length_mm)
    m2 = load_machine("kx10", ["compressor.corner_angle_deg=20", "controller.compress_pos_tol_mm=0.002"])
    assert PathSettings.from_machine(m2).compressor.corner_angle_rad == pytest.approx(math.radians(20.0))
    with pytest.raises(MachineConfigError, match="corner_angle_deg"):
        load_machine("kx10", ["compressor.corner_angle_deg=95"])
    with pytest.raises(MachineConfigError, match="max_block_length_mm"):
        load_machine("kx10", ["compressor.max_block_length_mm=0"])


@st.composite
def smooth_polylines(draw):
    """A random smooth plane-or-space curve (a few sinusoids) sampled every 0.1–0.5 mm."""
    n = draw(st.integers(20, 300))
    step = draw(st.floats(0.1, 0.5))
    amps = draw(st.lists(st.floats(0.0, 5.0), min_size=3, max_size=3))
    freqs = draw(st.lists(st.floats(0.01, 0.3), min_size=3, max_size=3))
    u = step * np.arange(n)
    pts = np.c_[10.0 + u, amps[0] * np.sin(freqs[0] * u) + amps[1] * np.cos(freqs[1] * u),
                amps[2] * np.sin(freqs[2] * u)]
    mode = draw(st.sampled_from(["COMPON", "COMPCURV", "COMPCAD"]))
    tol = draw(st.sampled_from([0.001, 0.005, 0.01, 0.05]))
    return pts, mode, tol


@hyp_settings(max_examples=25, deadline=None)
@given(smooth_polylines())
def test_property_every_programmed_point_within_tolerance(case):
    pts, mode, tol = case
    path, prog = path_of(program(pts, mode, head=f"G90 G64 F3000 CTOL={tol}"))
    dev = point_deviations(path, prog, 0)
    assert dev.max() <= tol + 1e-3
    # two-sided: the path within the tolerance of the programmed polyline (controller.path.error)
    assert interpolation_error(path).max_mm <= tol + 1e-6
    # and the path is continuous where elements meet
    s = path.geometry.s_start_mm[1:]
    left = path.evaluate(np.nextafter(s, -np.inf), 0)[0]
    right = path.evaluate(s, 0)[0]
    assert np.abs(left - right).max() <= 1e-9


@pytest.mark.parametrize("mode", ["COMPCAD", "COMPON", "G642 CTOL=0.01", "COMPCURV G642 CTOL=0.005"])
def test_columnar_builder_matches_the_per_block_reference(mode):
    """build_path and the per-block reference (tests/path/builder_reference.py) agree on dense
    polylines with the compressor or G642 over short blocks, with zero-length blocks, a corner,
    a feed change and a G0 in between."""
    from tests.path.test_builder_fast import assert_same_as_reference

    th = np.linspace(0.0, 1.2, 120)
    a = np.c_[40.0 * np.cos(th), 40.0 * np.sin(th)]
    a = np.insert(a, 30, a[29], axis=0)
    b = a[-1] + np.c_[np.linspace(0.2, 8.0, 40), np.zeros(40)]
    text = program(np.vstack([a, b]), mode).splitlines()
    text.insert(3 + 60, "F1500")
    text.insert(3 + 90, "G0 X0 Y10\nG1 X0.2 Y10.1")
    prog = read_program("t.mpf", text="\n".join(text))
    assert_same_as_reference(prog.blocks)
