"""G642/G645 over several short blocks (controller.path.blend.spanning_blends): chains of
length-limited corners become one curve within CTOL, tangent to the lines at both ends."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings as hyp_settings
from hypothesis import strategies as st

from controller.nc import read_program
from controller.path import PathSettings, build_path, interpolation_error
from controller.path.blend import BLEND_KIND_CODE, DEFAULT_RATIO, SpanSegment, zhao_d2_mm
from tests.path.test_blend import distance_to_point
from tests.path.test_compressor import circle_points, point_deviations, program


def path_of(text: str):
    prog = read_program("t.mpf", text=text)
    return build_path(prog.blocks, PathSettings()), prog


def span_elements(path) -> list[int]:
    return [e for e, seg in enumerate(path.geometry.curves) if isinstance(seg, SpanSegment)]


def test_u_turn_over_a_short_block_is_one_curve_within_ctol():
    """Two 90° corners 0.4 mm apart, CTOL = 0.1: each corner alone would need 0.354 mm of each
    line (more than half of the 0.4 mm block): one curve takes both, within 0.1 of both corners."""
    eps = 0.1
    path, prog = path_of("G642 CTOL=0.1 G1 X5 F1000\nY0.4\nX0\nM30")
    kinds = [e.kind for e in path.elements]
    assert kinds == ["line", "blend", "blend", "blend", "line"]  # block 0: line + curve, block 1: curve, block 2: curve + line
    assert [e.first_block for e in path.elements] == [0, 0, 1, 2, 2]
    assert np.all(path.joint_table.tangent_continuous)
    starts, lengths = path.element_table.s_start_mm, path.element_table.length_mm
    np.testing.assert_allclose(starts[1:], (starts + lengths)[:-1], atol=1e-12)
    # A and B: the trim the corners ask for, (1 + r)·2ε/sin β, is less than half the 5 mm lines
    cut = (1 + DEFAULT_RATIO) * zhao_d2_mm(eps, math.pi / 4)
    assert starts[1] == pytest.approx(5.0 - cut, abs=1e-12)
    np.testing.assert_allclose(path.evaluate(np.array([starts[4]]), 0)[0][0], (5.0 - cut, 0.4, 0.0), atol=1e-12)
    for corner in ((5, 0, 0), (5, 0.4, 0)):
        assert distance_to_point(path, starts[1], starts[4], corner) <= eps
    assert interpolation_error(path, step_mm=0.002).cam_to_path_max_mm <= eps + 1e-9
    # the middle block owns the curve between its two corners: the path names it there
    mid = 0.5 * (starts[2] + starts[3])
    assert path.line_at(np.array([mid]))[0] == prog.blocks[1].line


def test_dense_polyline_in_g642_is_smoothed_within_ctol():
    """A 0.17 mm polyline on a circle of R = 30 mm: 2ε/sin β needs ~0.42 mm per 0.32° corner,
    far more than half a block; the path stays within CTOL of every programmed point and is
    tangent continuous everywhere, with a few curves instead of a blend at every corner."""
    pts = circle_points(30.0, 0.17, 1.2 * math.pi)
    path, prog = path_of(program(pts, mode="G642 CTOL=0.01"))
    assert np.all(path.joint_table.tangent_continuous[1:])  # the G0 → G1 joint is a real corner
    assert len(span_elements(path)) >= len(pts) - 2  # every short block owns part of a curve
    assert point_deviations(path, prog, 0).max() <= 0.01 + 1e-9
    # the curvature stays near 1/R instead of spiking at every corner
    s = np.linspace(path.element_table.s_start_mm[1] + 1.0, path.length_mm - 1.0, 20001)
    k = np.linalg.norm(path.evaluate(s, 2)[2], axis=1)
    assert k.max() < 3.0 / 30.0


def test_real_corner_in_a_dense_polyline_keeps_its_own_blend():
    """A 90° corner between two dense runs: 2ε/sin β is small there, the corner is not length
    limited and keeps its Zhao blend (deviation (d2/2)·sin β = ε exactly)."""
    a = np.c_[np.linspace(5.0, 15.0, 51), np.zeros(51)]
    b = np.c_[np.full(50, 15.0), np.linspace(0.2, 10.0, 50)]
    path, prog = path_of(program(np.vstack([a, b]) + [0.0, 0.0], mode="G642 CTOL=0.01"))
    corner = 50  # the block ending at (15, 0)
    e = [i for i, el in enumerate(path.elements) if el.kind == "blend" and el.first_block == corner]
    assert len(e) == 1 and not isinstance(path.geometry.curves[path.geometry.member[e[0]]], SpanSegment)
    el = path.elements[e[0]]
    assert distance_to_point(path, el.s_start_mm, el.s_end_mm, (15.0, 0.0, 0.0)) == pytest.approx(0.01, abs=1e-9)


def test_g641_is_not_spanned():
    path, _ = path_of("G641 ADIS=0.5 G1 X5 F1000\nY0.4\nX0\nM30")
    assert not span_elements(path)


@hyp_settings(max_examples=20, deadline=None)
@given(st.integers(30, 200), st.floats(0.1, 0.3), st.floats(0.0, 3.0), st.floats(0.02, 0.3),
       st.sampled_from([0.005, 0.01, 0.03]))
def test_property_g642_within_ctol_of_every_point(n, step, amp, freq, eps):
    u = step * np.arange(n)
    pts = np.c_[5.0 + u, amp * np.sin(freq * u)]
    path, prog = path_of(program(pts, mode=f"G642 CTOL={eps}"))
    assert point_deviations(path, prog, 0).max() <= eps + 1e-6
    s = path.geometry.s_start_mm[1:]
    jump = np.abs(path.evaluate(np.nextafter(s, -np.inf), 0)[0] - path.evaluate(s, 0)[0]).max()
    assert jump <= 1e-8
