"""The independent jerk-limited reference (tests/benchmarks/jerk_reference.py) on analytic cases.

The reference is the yardstick of the optimality benchmark (issue 13), so it is checked against
closed forms it does not use: the S-curve rest-to-rest time of a straight line
(``controller.planner.scurve``, the textbook formula), and on a circle of radius R the speeds
√(a·R) and (j·R²)^(1/3): at constant speed v an axis in the circle's plane sees at most v²/R of
acceleration and v³/R² of jerk.  With exact per-axis limits the optimum need not run at constant
speed on a circle (the tests say what is exact).  Every case also passes its own 1 ms
finite-difference check (≤ 1.005 of each limit), and its s(t) goes forward from rest to rest.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.path import build_path
from controller.planner.scurve import scurve_rest_to_rest_time_s
from machine_models import load_machine
from tests.benchmarks.jerk_reference import reference
from tests.support.analytic_paths import AnalyticPath, Line
from tests.support.blocks import BlockMaker

FEED = 80.0
BASE = ("controller.max_path_jerk_mm_s3=50000",)


def machine(*overrides):
    return load_machine("kx10", BASE + overrides)


def assert_own_limits(result):
    check = result.check
    for key in ("velocity", "acceleration", "jerk", "path_jerk", "feed"):
        assert check[key] <= 1.005, (key, check)
    assert result.converged
    t = np.arange(0.0, result.time_s + 0.01, 0.001)
    s = result.s_at(t)
    assert np.all(np.diff(s) >= 0.0)
    assert s[0] == 0.0 and s[-1] == pytest.approx(result.path.length_mm, abs=1e-9)
    assert result.b_mm2_s2[0] == 0.0 and result.b_mm2_s2[-1] == 0.0


@pytest.mark.parametrize("length_mm, direction, overrides", [
    (10.0, (1.0, 0.0, 0.0), ()),  # a = 3 m/s² not reached (a²/j = 180 mm/s > F)
    (1.5, (1.0, 0.0, 0.0), ()),  # too short to reach the feed
    (8.0, (1.0, 1.0, 1.0), tuple(f"axes.{a}.max_accel_mm_s2=400" for a in "xyz")),  # a reached; per-axis / |T_i|
])
def test_straight_line_matches_the_closed_form(length_mm, direction, overrides):
    mach = machine(*overrides)
    d = np.asarray(direction) / np.linalg.norm(direction)
    line = AnalyticPath([Line((0.0, 0.0, 0.0), tuple(length_mm * d))])
    result = reference(line, mach, feed_mm_s=FEED)
    axes = list(mach.axes)
    with np.errstate(divide="ignore"):
        v = min(FEED, *(ax.max_velocity_mm_s / abs(t) for ax, t in zip(axes, d)))
        a = min(ax.max_accel_mm_s2 / abs(t) for ax, t in zip(axes, d))
        j = min(mach.controller.max_path_jerk_mm_s3, *(ax.max_jerk_mm_s3 / abs(t) for ax, t in zip(axes, d)))
    expected = scurve_rest_to_rest_time_s(length_mm, v, a, j)
    assert result.time_s == pytest.approx(expected, rel=0.005)
    assert_own_limits(result)


def circle(radius_mm: float, turns: int):
    """``turns`` full circles in XY from rest to rest, starting at the origin (on the circle)."""
    maker = BlockMaker(feed_mm_s=FEED)
    for _ in range(turns):
        maker.arc((0.0, 0.0, 0.0), cw=False, center_mm=(radius_mm, 0.0, 0.0))
    return build_path(maker.blocks)


def middle_turn(result, radius_mm: float, first: float, last: float):
    turn = 2.0 * math.pi * radius_mm
    keep = (result.s_mm >= first * turn) & (result.s_mm <= last * turn)
    return result.speed_mm_s[keep], result.node_time_s[keep]


def test_circle_acceleration_bound_touches_sqrt_a_r():
    """Jerk far away (1000 m/s³): where the normal is along X or Y (the tangent along the other
    axis) that axis carries the whole v²/R whatever s̈ is, so the exact per-axis optimum passes
    those points at √(a·R) and may run faster in between (at 45° each axis sees v²/(√2·R))."""
    radius, a = 1.0, 1000.0
    mach = machine(*(f"axes.{ax}.max_accel_mm_s2={a}" for ax in "xyz"),
                   *(f"axes.{ax}.max_jerk_mm_s3=1000000" for ax in "xyz"), "controller.max_path_jerk_mm_s3=1000000")
    result = reference(circle(radius, 2), mach)
    cap = math.sqrt(a * radius)
    v, _ = middle_turn(result, radius, 0.75, 1.25)
    assert v.min() == pytest.approx(cap, rel=0.005)
    assert v.max() <= math.sqrt(math.sqrt(2.0) * a * radius) * 1.005
    assert_own_limits(result)


def test_circle_jerk_bound_is_not_slower_than_the_constant_speed_cap():
    """R = 2 mm at the issue's limits: the constant speed (j·R²)^(1/3) = 58.5 mm/s (< √(a·R),
    < F) meets every limit on the circle, so the optimum is not slower over a middle turn; it is
    not much faster either: where the tangent is along an axis that axis' jerk is
    s⃛ − v³/R², so |s⃛| ≤ J bounds v³ ≤ (j + J)·R² there.  (The exact per-axis optimum does weave:
    measured 59.9-61 mm/s, the speed rising where the axes share the centripetal jerk.)"""
    radius = 2.0
    mach = machine()
    result = reference(circle(radius, 2), mach)
    j = min(ax.max_jerk_mm_s3 for ax in mach.axes)
    big_j = mach.controller.max_path_jerk_mm_s3
    cap = (j * radius ** 2) ** (1.0 / 3.0)
    assert cap < math.sqrt(min(ax.max_accel_mm_s2 for ax in mach.axes) * radius) < FEED
    v, t = middle_turn(result, radius, 0.5, 1.5)
    assert t[-1] - t[0] <= 2.0 * math.pi * radius / cap * 1.001
    assert v.min() >= cap * 0.995
    assert v.max() <= ((j + big_j) * radius ** 2) ** (1.0 / 3.0) * 1.005
    assert_own_limits(result)
