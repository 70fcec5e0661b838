"""controller.path.travel: the exact path against the software limits, the first line that leaves
them, and the set-points counted beyond them during a run."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, strategies as st

from controller.nc import read_program
from controller.path import PathSettings, build_path
from controller.path.travel import ROUND_MM, TravelError, TravelWatch, check_travel, travel_excesses

KX10 = [(-400.0, 400.0), (-300.0, 300.0), (-250.0, 250.0)]


def _path(text: str):
    return build_path(read_program("t.mpf", text=text).blocks, PathSettings())


def test_a_path_inside_the_travel_has_no_excess():
    assert travel_excesses(_path("G1 X400 Y-300 Z250 F1000\nG1 X-400 Y300 Z-250"), KX10) == ()


def test_a_line_beyond_a_limit_names_the_block_that_moves_there():
    path = _path("G1 X100 F1000\nX500\nX0\nY-301")
    (x, y) = travel_excesses(path, KX10)
    assert (x.axis, x.side, x.value_mm, x.limit_mm, x.loc.line) == ("x", "max", 500.0, 400.0, 2)
    assert (y.axis, y.side, y.value_mm, y.limit_mm, y.loc.line) == ("y", "min", -301.0, -300.0, 4)
    with pytest.raises(TravelError) as info:
        check_travel(path, KX10, machine="kx10")
    assert info.value.loc.line == 2 and "X 500 mm, above the software limit max_mm = 400 mm of axis X of kx10" in (
        info.value.message)
    assert check_travel(path, KX10, allow=True) == (x, y)


def test_an_arc_that_bulges_out_between_points_inside_is_caught_exactly():
    """G3 from (390, 0) to (390, 20) with CR=-10.5 (the long way): centre x = 390 + √(10.5² − 10²)."""
    (x,) = travel_excesses(_path("G1 X390 F1000\nG3 X390 Y20 CR=-10.5\nG1 X0"), KX10)
    assert x.loc.line == 2 and x.value_mm == pytest.approx(390 + math.sqrt(10.5**2 - 10**2) + 10.5, abs=1e-9)
    assert travel_excesses(_path("G1 X390 F1000\nG3 X390 Y20 CR=10\nG1 X0"), KX10) == ()  # touches 400: on it


def test_a_spline_that_dips_below_its_points_is_caught():
    """CSPLINE through points at Z >= 0 overshoots below Z0 (programs/sample.mpf dips 0.97 mm)."""
    text = "G1 X0 Z1 F1000\nCSPLINE\nX5 Z0\nX10 Z3\nX15 Z0\nX20 Z3\nG1 X25"
    path = _path(text)
    lo = path.bounding_box()[0][2]
    assert lo < -1e-3  # the dip below every programmed Z
    (z,) = travel_excesses(path, [(-400, 400), (-300, 300), (lo / 2, 250)])
    assert z.value_mm == pytest.approx(lo, abs=1e-12) and z.loc.text.startswith("X")
    assert travel_excesses(path, [(-400, 400), (-300, 300), (lo - 1e-6, 250)]) == ()


@given(st.lists(st.tuples(st.floats(-500, 500), st.floats(-350, 350), st.booleans(), st.floats(5, 60)),
                min_size=1, max_size=6))
def test_the_exact_extremes_agree_with_a_dense_sampling(moves):
    lines = ["G1 F1000"]
    for x, y, arc, r in moves:
        lines.append(f"G2 X{x:.3f} Y{y:.3f} CR={-r:.3f}" if arc else f"G1 X{x:.3f} Y{y:.3f}")
    try:
        path = _path("\n".join(lines))
    except Exception:  # an arc whose radius cannot reach: not this test's subject
        return
    excess = {(e.axis, e.side): e.value_mm for e in travel_excesses(path, KX10)}
    sampled = path.sample(0.01)[1]
    for i, axis in enumerate("xyz"):
        lo, hi = KX10[i]
        for side, value in (("min", sampled[:, i].min()), ("max", sampled[:, i].max())):
            exact = excess.get((axis, side))
            beyond = value < lo - ROUND_MM if side == "min" else value > hi + ROUND_MM
            if beyond:  # a sample beyond the limit: the exact check must see it, at least as far
                assert exact is not None and (exact <= value + 1e-9 if side == "min" else exact >= value - 1e-9)
            if exact is not None:  # the exact extreme is at most a chord's sagitta beyond the samples
                assert abs(exact - value) < 1e-3


def test_the_watch_counts_the_set_points_beyond_and_the_worst_time():
    (x,) = travel_excesses(_path("G1 X500 F1000"), KX10)
    watch = TravelWatch([x])
    t = np.arange(0, 101) * 0.01
    pos = np.zeros((101, 3))
    pos[:, 0] = np.linspace(0, 500, 101)  # 5 mm a row: rows 81..100 are beyond 400
    for k in range(0, 101, 30):  # in chunks, as the cycle loop hands them on
        watch(SimpleNamespace(t_s=t[k:k + 30], pos_mm=pos[k:k + 30]), None)
    ((ex, cycles, t_worst),) = watch.results()
    assert ex is x and cycles == 20 and t_worst == pytest.approx(1.0)
