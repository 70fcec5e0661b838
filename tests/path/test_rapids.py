"""Dog-leg rapids: the G0 polyline where the axes arrive, and its elements in the path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.nc import read_program
from controller.path import PathSettings, build_path
from controller.path.rapids import dog_leg_points
from machine_models import load_machine


def test_three_axis_g0_with_different_rates_breaks_where_the_axes_arrive():
    # x 100 mm at 500 mm/s arrives at 0.2 s, y 50 at 250 at 0.2 s too, z -30 at 100 at 0.3 s
    assert dog_leg_points((0, 0, 0), (100, 50, -30), (500, 250, 100)) == [(0, 0, 0), (100.0, 50.0, -20.0),
                                                                          (100, 50, -30)]
    # x arrives at 0.1 s, y at 0.2 s, z at 0.4 s: two breakpoints
    pts = dog_leg_points((1, 2, 3), (51, 42, -37), (500, 200, 100))
    np.testing.assert_allclose(pts, [(1, 2, 3), (51, 22, -7), (51, 42, -17), (51, 42, -37)])
    # one axis, or equal arrival times: a single leg
    assert dog_leg_points((0, 0, 0), (0, 0, 5), (1, 2, 3)) == [(0, 0, 0), (0, 0, 5)]
    assert dog_leg_points((0, 0, 0), (10, 20, 0), (100, 200, 5)) == [(0, 0, 0), (10, 20, 0)]


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(-300, 300), min_size=6, max_size=6), st.lists(st.floats(10, 1000), min_size=3, max_size=3))
def test_every_leg_moves_each_axis_at_most_at_its_rate(coords, rates):
    start, end = tuple(coords[:3]), tuple(coords[3:])
    pts = np.array(dog_leg_points(start, end, tuple(rates)))
    np.testing.assert_array_equal(pts[0], start)
    np.testing.assert_array_equal(pts[-1], end)
    legs = np.diff(pts, axis=0)
    # each leg takes the time of its slowest axis; no axis goes back or beyond its end
    times = np.max(np.abs(legs) / np.asarray(rates), axis=1)
    assert np.sum(times) == pytest.approx(max(abs(e - s) / r for s, e, r in zip(start, end, rates)), rel=1e-9,
                                          abs=1e-12)
    assert np.all(np.sign(legs) * np.sign(np.subtract(end, start)) >= 0)
    for leg in legs:  # along a leg the moving axes all run at their rates
        moving = np.abs(leg) > 1e-9
        if moving.sum() > 1:
            speeds = np.abs(leg[moving]) / np.asarray(rates)[moving]
            np.testing.assert_allclose(speeds, speeds[0], rtol=1e-6)


def test_dog_leg_g0_becomes_line_elements_of_its_block():
    prog = read_program("t.nc", text="G21 G0 X100 Y50 Z-30\nG1 X0 F1000\nM30", dialect="fanuc")
    mach = load_machine("kx10", ["controller.rapid_mode=dog_leg", "axes.x.rapid_mm_s=500", "axes.y.rapid_mm_s=250",
                                 "axes.z.rapid_mm_s=100"])
    path = build_path(prog.blocks, PathSettings.from_machine(mach))
    els = path.elements
    assert [(e.kind, e.first_block, e.rapid) for e in els] == [("line", 0, True), ("line", 0, True),
                                                               ("line", 1, False)]
    assert els[0].length_mm == pytest.approx(math.dist((0, 0, 0), (100, 50, -20)))
    np.testing.assert_allclose(path.evaluate([els[1].s_start_mm], 0)[0][0], (100, 50, -20))
    assert path.block_end_s_mm[0] == pytest.approx(els[0].length_mm + 10.0)
    # the interpolated mode (the default) keeps one straight G0
    plain = build_path(prog.blocks, PathSettings.from_machine(load_machine("kx10")))
    assert len(plain.elements) == 2
