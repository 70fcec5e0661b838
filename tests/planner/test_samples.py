"""Path -> PathSamples: the grid holds every joint, the joint facts are where the program puts them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.errors import CncError, PlanningError
from controller.nc import read_program
from controller.path import PathSettings, build_path
from controller.planner import DEFAULT_STEP_MM, Profile, path_samples, profile_for
from machine_models import load_machine

PROGRAM = """G1 X10 Y10 F600
X20 F1200
Y20
G9 X30
G1 X40
G3 X50 Y30 CR=10
G0 X0 Y0
M30
"""
D = math.hypot(10, 10)  # the first block's length


def samples_of(text: str, *overrides: str):
    machine = load_machine("kx10", list(overrides))
    prog = read_program("t.mpf", text=text, dialect="sinumerik")
    path = build_path(prog.blocks, PathSettings.from_machine(machine))
    return path, machine, path_samples(path, machine)


def test_joints_become_knees_stops_and_curvature_jumps():
    _, _, smp = samples_of(PROGRAM)
    # corners in G64: after X10 Y10, X20 and Y20 (line → line, not tangent)
    np.testing.assert_allclose(smp.knee_s_mm, [D, D + 10, D + 20], atol=1e-9)
    np.testing.assert_array_equal(smp.knee_line, [2, 3, 4])
    # G9 stops at its end; G3 -> G0 changes the motion: a stop
    np.testing.assert_allclose(smp.stop_s_mm, [D + 30, D + 40 + 0.5 * math.pi * 10], atol=1e-9)
    # X40 -> G3 CR=10 is tangent: the curvature jumps from 0 to 1/10 towards the centre (+y)
    np.testing.assert_allclose(smp.jump_s_mm, [D + 40], atol=1e-9)
    np.testing.assert_allclose(smp.jump_dk, [[0.0, 0.1, 0.0]], atol=1e-12)
    # at the jump the sample carries the larger curvature of the two sides
    k = smp.jump_index[0]
    np.testing.assert_allclose(smp.curvature[k], [0.0, 0.1, 0.0], atol=1e-12)
    arc_end = D + 40 + 0.5 * math.pi * 10
    ends = [D, D + 10, D + 20, D + 30, D + 40, arc_end, arc_end + math.hypot(50, 30)]
    np.testing.assert_allclose(smp.block_end_s_mm, ends, atol=1e-9)  # (M30 adds no block end)
    # the arc is sampled at the nominal step at most; a straight block's middle may be sparser
    # (tests/planner/test_line_grid.py), its samples next to each joint are nominal
    arc = (smp.s_mm >= D + 40 - 1e-9) & (smp.s_mm <= arc_end + 1e-9)
    assert np.max(np.diff(smp.s_mm[arc])) <= DEFAULT_STEP_MM + 1e-12
    for joint in ends:
        near = np.abs(smp.s_mm - joint) <= DEFAULT_STEP_MM + 1e-9
        assert np.count_nonzero(near) >= 2 if joint < ends[-1] else np.count_nonzero(near) >= 1


def test_feed_is_the_lower_of_two_blocks_at_a_boundary_and_the_rapid_rate_on_g0():
    _, machine, smp = samples_of(PROGRAM)
    at = {round(float(s), 6): f for s, f in zip(smp.s_mm, smp.feed_mm_s)}
    assert at[round(D, 6)] == pytest.approx(10.0)  # F600 | F1200 mm/min
    inner = (smp.s_mm > D + 1) & (smp.s_mm < D + 9)
    assert np.all(smp.feed_mm_s[inner] == pytest.approx(20.0))
    last = smp.s_mm > smp.stop_s_mm[-1] + 1e-6
    assert np.all(smp.feed_mm_s[last] == machine.controller.rapid_feed_mm_s)


def test_feed_override_scales_every_programmed_feed():
    _, _, plain = samples_of(PROGRAM)
    _, _, half = samples_of(PROGRAM, "controller.feed_override=0.5")
    # the straight blocks' stopping zones follow the feed, so the grids differ in the lines'
    # middles: compare at the samples both hold (the same uniform positions)
    _, a, b = np.intersect1d(plain.s_mm, half.s_mm, assume_unique=True, return_indices=True)
    assert a.size > 0.5 * half.s_mm.size
    moving = plain.feed_mm_s[a] < 100.0  # G1 blocks (not the rapid)
    np.testing.assert_allclose(half.feed_mm_s[b][moving], 0.5 * plain.feed_mm_s[a][moving], rtol=1e-15)


def test_a_zero_feed_is_a_planning_error_naming_the_block():
    path, machine, _ = samples_of(PROGRAM)
    with pytest.raises(PlanningError) as info:
        path_samples(_ZeroFeed(path), machine)
    assert isinstance(info.value, CncError) and info.value.loc.line == 1


class _ZeroFeed:
    """A path whose programmed feed is zero everywhere (the NC reader refuses F0 itself)."""

    def __init__(self, path):
        self._path = path

    def __getattr__(self, name):
        return getattr(self._path, name)

    def feed_at(self, s_mm, *, sorted_input=False):
        return 0.0 * self._path.feed_at(s_mm, sorted_input=sorted_input)


def test_profile_is_brisk_only_when_every_block_is_brisk_or_drive():
    def profile(text):
        return profile_for(read_program("t.mpf", text=text, dialect="sinumerik").blocks)

    assert profile("G1 X10 F600\nM30") is Profile.SOFT
    assert profile("BRISK\nG1 X10 F600\nM30") is Profile.BRISK
    assert profile("DRIVE\nG1 X10 F600\nM30") is Profile.BRISK
    assert profile("BRISK\nG1 X10 F600\nSOFT\nX20\nM30") is Profile.SOFT


def test_g0_on_a_diagonal_runs_at_the_slower_axis_rate_along_its_tangent():
    """Interpolated G0 (X100 Z-100, a 45° diagonal) with axes.z.rapid_mm_s = 100: z moves at its
    rate, so the path speed is 100/|T_z| = 100·√2 mm/s, below the path rate of 500 mm/s; a G0
    along x alone keeps the path rate.  With the default per-axis rates every G0 runs at the path rate."""
    text = "G0 X100 Z-100\nG0 X300\nM30"
    _, machine, smp = samples_of(text, "axes.z.rapid_mm_s=100")
    diag = smp.s_mm < 100.0 * math.sqrt(2.0) - 1e-6
    along_x = smp.s_mm > 100.0 * math.sqrt(2.0) + 1e-6
    np.testing.assert_allclose(smp.feed_mm_s[diag], 100.0 * math.sqrt(2.0), rtol=1e-12)
    np.testing.assert_allclose(smp.feed_mm_s[along_x], machine.controller.rapid_feed_mm_s, rtol=1e-15)
    # the boundary sample takes the lower of its two sides
    k = int(np.argmin(np.abs(smp.s_mm - 100.0 * math.sqrt(2.0))))
    assert smp.feed_mm_s[k] == pytest.approx(100.0 * math.sqrt(2.0), rel=1e-12)
    _, default, plain = samples_of(text)
    assert np.all(plain.feed_mm_s == default.controller.rapid_feed_mm_s)


def test_a_slow_z_rapid_makes_the_diagonal_g0_take_its_z_time():
    """End to end: the diagonal G0 above takes at least 100 mm / 100 mm/s on z, and is faster
    (a path-rate G0 of 141 mm) with the default rates."""
    from controller.simulate import simulate

    prog = read_program("t.mpf", text="G0 X100 Z-100\nM30", dialect="sinumerik")
    slow = simulate(prog, "kx10", overrides=["axes.z.rapid_mm_s=100"])
    fast = simulate(prog, "kx10")
    assert slow.metrics["cycle_time_s"] >= 100.0 / 100.0
    assert fast.metrics["cycle_time_s"] < slow.metrics["cycle_time_s"]
    v_z = np.abs(np.diff(slow.trajectory.pos_mm[:, 2])) / slow.machine.ipo_cycle_s
    assert v_z.max() <= 100.0 * (1 + 1e-6)


def test_a_sample_on_a_joint_carries_the_larger_dk_ds_of_its_two_sides():
    """A blend whose curvature runs down to 0 at its end meets the next line with |Q| = |dK/ds|
    of the blend (not the line's 0): the joint sample carries it, so the centripetal jerk cap
    v³·|Q_i| <= j_i sees the blend's end."""
    machine = load_machine("kx10")
    prog = read_program("t.ngc", text="G21 G64 P0.1\nG1 X10 F1200\nX10 Y10\nX20 Y10\nM2", dialect="linuxcnc")
    path = build_path(prog.blocks, PathSettings.from_machine(machine))
    smp = path_samples(path, machine)
    blends = [e for e in path.elements if e.kind == "blend"]
    assert blends
    for e in blends:
        for s_joint, inside in ((e.s_start_mm, e.s_start_mm + 1e-7), (e.s_end_mm, e.s_end_mm - 1e-7)):
            q_blend = np.linalg.norm(path.evaluate([inside], 3)[3][0])
            assert q_blend > 1.0  # the blend's curvature changes at its ends
            k = int(np.argmin(np.abs(smp.s_mm - s_joint)))
            assert abs(smp.s_mm[k] - s_joint) < 1e-9
            assert np.linalg.norm(smp.dcurvature[k]) == pytest.approx(q_blend, rel=1e-4)
