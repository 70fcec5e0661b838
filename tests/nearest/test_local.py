"""Local nearest points (``project_local``): the global nearest point on paths that do not come back
near themselves (a theorem, checked by hypothesis against brute force), the brute-force local
definition on retraced paths, and the own pass where passes lie on top of each other."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.nearest import LOCAL_REACH, Curve, local_window_mm, project_local, project_to_polyline
from tests.nearest.test_property import brute_polyline
from controller.nearest.local import _longest_non_decreasing
from controller.nearest import ordered_homes


def point_at(pts: np.ndarray, s: np.ndarray, s_mm: float) -> np.ndarray:
    """The polyline point at parameter s_mm, found on its segment (independent of np.interp)."""
    k = int(np.clip(np.searchsorted(s, s_mm, side="right") - 1, 0, len(s) - 2))
    length = s[k + 1] - s[k]
    t = 0.0 if length == 0.0 else (s_mm - s[k]) / length
    return pts[k] + t * (pts[k + 1] - pts[k])


def brute_local(q: np.ndarray, pts: np.ndarray, s_home: np.ndarray) -> np.ndarray:
    """The local definition by brute force: nearest among the segments whose s range meets
    [s_h − 3R, s_h + 3R], R = |q − c(s_h)|, and the segment holding s_h and its two neighbours."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    out = np.empty(len(q))
    for i in range(len(q)):
        w = LOCAL_REACH * np.linalg.norm(q[i] - point_at(pts, s, s_home[i]))
        k = int(np.clip(np.searchsorted(s, s_home[i], side="right") - 1, 0, len(s) - 2))
        index = np.arange(len(s) - 1)
        ok = np.flatnonzero(((s[1:] >= s_home[i] - w) & (s[:-1] <= s_home[i] + w)) | (np.abs(index - k) <= 1))
        out[i] = min(brute_polyline(q[i:i + 1], pts[k:k + 2])[0] for k in ok)
    return out


# a path whose every segment points within 45° of +x never comes back: the arc between two of its
# points is at most √2 × their distance, and home and foot are within 2R, so the foot lies within
# 2√2 R < 3R of arc length from the home: the local nearest point is the global one, for any R
@st.composite
def cone_paths(draw):
    n = draw(st.integers(2, 40))
    lengths = draw(st.lists(st.floats(0.01, 5.0), min_size=n - 1, max_size=n - 1))
    polar = draw(st.lists(st.floats(0.0, np.pi / 4), min_size=n - 1, max_size=n - 1))
    azimuth = draw(st.lists(st.floats(0.0, 2 * np.pi), min_size=n - 1, max_size=n - 1))
    d = np.column_stack([np.cos(polar), np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth)])
    return np.vstack([[0.0, 0.0, 0.0], np.cumsum(np.asarray(lengths)[:, None] * d, axis=0)])


@settings(max_examples=200, deadline=None)
@given(pts=cone_paths(), data=st.data())
def test_local_equals_global_brute_force_on_paths_that_do_not_come_back(pts, data):
    curve = Curve.from_points(pts)
    m = data.draw(st.integers(1, 30))
    home = np.asarray(data.draw(st.lists(st.floats(0.0, float(curve.s_mm[-1])), min_size=m, max_size=m)))
    offset = np.asarray(data.draw(st.lists(st.tuples(*[st.floats(-10.0, 10.0)] * 3), min_size=m, max_size=m)))
    q = np.array([point_at(pts, curve.s_mm, h) for h in home]) + offset
    got = project_local(q, curve, home)
    np.testing.assert_allclose(got.distance_mm, brute_polyline(q, pts), rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.distance_mm, project_to_polyline(q, curve).distance_mm, rtol=0, atol=1e-12)


@pytest.mark.parametrize("turn_deg", [0.0, 30.0, 60.0, 89.0, 90.0])
def test_a_corner_turning_by_up_to_90_degrees_keeps_the_global_foot(turn_deg):
    # points all around a corner, homes anywhere on the first leg within 10 mm of the corner
    turn = np.radians(turn_deg)
    pts = np.array([[-20.0, 0.0, 0.0], [0.0, 0.0, 0.0], [20 * np.cos(turn), 20 * np.sin(turn), 0.0]])
    curve = Curve.from_points(pts)
    rng = np.random.default_rng(int(turn_deg))
    home = rng.uniform(10.0, 20.0, 4000)
    q = np.array([point_at(pts, curve.s_mm, h) for h in home]) + rng.uniform(-8.0, 8.0, (4000, 3))
    np.testing.assert_allclose(project_local(q, curve, home).distance_mm, brute_polyline(q, pts), rtol=0,
                               atol=1e-12)


def test_the_window_is_three_times_the_distance_to_the_home_point_and_holds_the_neighbours():
    pts = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 2.0, 0.0]])
    q = np.array([[4.0, 3.0, 0.0], [2.0, 0.0, 0.0], [10.0, 1.0, 0.0]])
    np.testing.assert_allclose(local_window_mm(q, Curve.from_points(pts), np.array([0.0, 2.0, 11.0])),
                               [15.0, 8.0, 1.0])


@pytest.mark.parametrize("turn_deg", [120.0, 150.0, 179.0])
def test_a_sharp_corner_at_the_end_of_the_home_segment_is_judged_with_both_legs(turn_deg):
    turn = np.radians(turn_deg)
    pts = np.array([[-20.0, 0.0, 0.0], [0.0, 0.0, 0.0], [20 * np.cos(turn), 20 * np.sin(turn), 0.0]])
    curve = Curve.from_points(pts)
    rng = np.random.default_rng(int(turn_deg))
    home = rng.uniform(0.0, 40.0, 2000)
    q = np.array([point_at(pts, curve.s_mm, h) for h in home]) + rng.uniform(-3.0, 3.0, (2000, 3))
    np.testing.assert_allclose(project_local(q, curve, home).distance_mm, brute_polyline(q, pts), rtol=0,
                               atol=1e-12)


@st.composite
def retraced_paths(draw):
    """Back-and-forth lines and repeated polygons (circles), slightly perturbed."""
    passes = draw(st.integers(2, 12))
    kind = draw(st.sampled_from(["back_and_forth", "circle"]))
    if kind == "back_and_forth":
        base = np.array([[0.0, 0.0, 0.0], [draw(st.floats(0.5, 20.0)), 0.0, 0.0]])
        pts = np.vstack([base[i % 2] for i in range(passes + 1)])
    else:
        k = draw(st.integers(3, 24))
        r = draw(st.floats(0.5, 20.0))
        phi = np.linspace(0.0, 2 * np.pi * passes, k * passes + 1)
        pts = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.zeros_like(phi)])
    noise = draw(st.floats(0.0, 0.01))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    return pts + rng.uniform(-noise, noise, pts.shape)


@settings(max_examples=150, deadline=None)
@given(pts=retraced_paths(), data=st.data())
def test_local_equals_the_brute_force_local_definition_on_retraced_paths(pts, data):
    curve = Curve.from_points(pts)
    m = data.draw(st.integers(1, 30))
    home = np.asarray(data.draw(st.lists(st.floats(0.0, float(curve.s_mm[-1])), min_size=m, max_size=m)))
    offset = np.asarray(data.draw(st.lists(st.tuples(*[st.floats(-2.0, 2.0)] * 3), min_size=m, max_size=m)))
    q = np.array([point_at(pts, curve.s_mm, h) for h in home]) + offset
    got = project_local(q, curve, home)
    np.testing.assert_allclose(got.distance_mm, brute_local(q, pts, home), rtol=0, atol=1e-9)
    # never nearer than the global nearest point
    assert np.all(got.distance_mm >= brute_polyline(q, pts) - 1e-12)


def test_each_point_is_measured_against_its_own_pass():
    # 40 passes of a 10 mm line, pass k at y = 0.01 k mm, alternating direction: a point
    # 0.008 mm beside pass 20 (its home) is 0.008 mm from its own pass, 0.002 mm from pass 21
    pts = np.vstack([[[0.0, 0.01 * k, 0.0], [10.0, 0.01 * k, 0.0]][::1 if k % 2 == 0 else -1] for k in range(40)])
    curve = Curve.from_points(pts)
    k = 20
    s_home = curve.s_mm[2 * k] + 5.0  # the middle of pass 20 (its 2k-th vertex starts it)
    q = np.array([[5.0, 0.01 * k + 0.003, 0.0], [5.0, 0.01 * k + 0.008, 0.0]])
    got = project_local(q, curve, np.full(2, s_home))
    np.testing.assert_allclose(got.distance_mm, [0.003, 0.008], atol=1e-12)
    np.testing.assert_allclose(project_to_polyline(q, curve).distance_mm, [0.003, 0.002], atol=1e-12)
    assert np.all(np.abs(got.s_mm - s_home) < 0.1)


@settings(max_examples=200, deadline=None)
@given(x=st.lists(st.integers(0, 6), min_size=0, max_size=25))
def test_longest_non_decreasing_subsequence_equals_dynamic_programming(x):

    x = np.asarray(x, dtype=float)
    got = _longest_non_decreasing(x)
    assert np.all(np.diff(got) > 0) and np.all(np.diff(x[got]) >= 0)
    best = [1] * x.size  # O(K²) dynamic programming: longest ending at each index
    for i in range(x.size):
        for j in range(i):
            if x[j] <= x[i]:
                best[i] = max(best[i], best[j] + 1)
    assert got.size == max(best, default=0)


def test_ordered_homes_follow_the_path_where_a_point_is_nearer_to_another_pass():
    # an out-and-back path along x with the return 0.05 mm above; the CAM points of the way out,
    # in order, but the third lies 0.04 mm up: nearer to the way back than to its own pass

    path = Curve.from_points(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 0.05, 0.0], [0.0, 0.05, 0.0]]))
    cam = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.04, 0.0], [4.0, 0.0, 0.0], [5.0, 0.0, 0.0]])
    home = ordered_homes(cam, path)
    np.testing.assert_allclose(home, [1.0, 2.0, 3.0, 4.0, 5.0], atol=1e-12)
    np.testing.assert_allclose(project_local(cam, path, home).distance_mm, [0, 0, 0.04, 0, 0], atol=1e-12)


def test_the_window_holds_both_neighbours_of_the_home_segment_whatever_the_rounding():
    """A line and its return pass, the return a few µm nearer: a point 1 mm beside the first pass
    has W = max(3 mm, its segment) and must see the neighbour segment, also where s_h + W rounds
    to just below the segment's end (45 of these 9000 points missed it before the ulp margin)."""
    rng = np.random.default_rng(1)
    for _ in range(300):
        length = rng.uniform(0.5, 20.0)
        pts = np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0], [0.0, 0.0, 0.0]]) + rng.uniform(-0.01, 0.01, (3, 3))
        curve = Curve.from_points(pts)
        home = rng.uniform(0.0, curve.s_mm[1], 30)
        side = np.array([0.0, 0.0, 1.0]) * rng.choice([-1, 1], (30, 1))
        q = np.array([point_at(pts, curve.s_mm, h) for h in home]) + side
        np.testing.assert_allclose(project_local(q, curve, home).distance_mm, brute_local(q, pts, home), rtol=0,
                                   atol=1e-9)
