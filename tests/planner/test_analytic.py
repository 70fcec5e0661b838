"""Feed planner against closed-form cases: lines, circles, look-ahead, knees (plan_feed).

Each case: cycle time within 0.5 % + one IPO cycle of the analytic value, set-point limits
(finite differences) within 0.5 %, and the toppra lower bound below the cycle time.
"""

import numpy as np
import pytest
from scipy.integrate import quad

from controller.ipo.setpoints import interpolate
from controller.planner import LimitReason, PlannerLimits, Profile, plan_feed, velocity_limit
from tests.support.analytic_paths import AnalyticPath, Helix, Line, setpoint_limit_ratios
from controller.planner.reference import reference_time
from controller.planner.scurve import scurve_distance_mm, scurve_reachable_speed_mm_s, scurve_time_s

IPO_S = 0.001
A, J = 3000.0, 50000.0


def limits(c=0.0, a=A, j=J, lookahead=1000, **kw) -> PlannerLimits:
    """The test machine; c > 0: the MD20602/MD20603 split with share c, else the exact mode."""
    base = dict(v_max_mm_s=(2000.0,) * 3, a_max_mm_s2=(a,) * 3, j_max_mm_s3=(j,) * 3,
                max_path_jerk_mm_s3=1e12, curv_effect_on_path_accel=c, curv_effect_on_path_jerk=c,
                accel_split="md20602" if c > 0 else "exact", ipo_cycle_s=IPO_S,
                chord_tolerance_mm=0.01, lookahead_blocks=lookahead)
    base.update(kw)
    return PlannerLimits(**base)


def assert_time(plan, expected_s):
    assert abs(plan.duration_s - expected_s) <= 0.005 * expected_s + IPO_S, (plan.duration_s, expected_s)


def assert_limits(path, samples, lim, plan, jerk=True):
    traj = interpolate(plan, path.position_at, lim.ipo_cycle_s)
    r = setpoint_limit_ratios(traj, lim, knee_s_mm=samples.knee_s_mm)
    assert r["velocity"] <= 1.005 and r["accel"] <= 1.005 and r["knee_accel"] <= 1.005, r
    if jerk:
        assert r["jerk"] <= 1.005, r
    assert np.all(np.diff(traj.s_mm) >= -1e-12)
    assert traj.s_mm[-1] == pytest.approx(samples.length_mm, abs=1e-9) and traj.feed_mm_s[-1] == 0.0
    return traj


def assert_above_reference(samples, lim, plan):
    ref = reference_time(samples, lim)
    assert ref.reference_time_s <= plan.duration_s * (1 + 1e-6), (ref.reference_time_s, plan.duration_s)


def rest_to_rest_s(length, v, a, j):
    """Time-optimal S-curve rest to rest with cruise at v (formula, not the code under test)."""
    t_acc = v / a + a / j if v >= a * a / j else 2.0 * np.sqrt(v / j)
    d_acc = 0.5 * v * t_acc
    assert 2 * d_acc <= length
    return length / v + t_acc


@pytest.mark.parametrize("feed, reaches_a", [(400.0, True), (80.0, False)])
def test_line_rest_to_rest(feed, reaches_a):
    path = AnalyticPath([Line((0, 0, 0), (100, 0, 0))])
    samples = path.samples(feed, ds_mm=0.1, block_mm=1.0)
    lim = limits()
    plan = plan_feed(samples, lim)
    assert (feed >= A * A / J) == reaches_a
    expected = 100 / feed + feed / A + A / J if reaches_a else 100 / feed + 2 * np.sqrt(feed / J)
    assert expected == pytest.approx(rest_to_rest_s(100, feed, A, J))
    assert_time(plan, expected)
    assert_limits(path, samples, lim, plan)
    assert_above_reference(samples, lim, plan)


def test_line_brisk_trapezoid_and_diagonal_axis_share():
    # 45° in XY: each axis carries 1/√2 of the path acceleration, so a_path = √2·a
    path = AnalyticPath([Line((0, 0, 0), (50, 50, 0))])
    samples = path.samples(300.0, ds_mm=0.05)
    lim = limits()
    plan = plan_feed(samples, lim, Profile.BRISK)
    a_path = A * np.sqrt(2.0)
    assert_time(plan, path.length_mm / 300.0 + 300.0 / a_path)
    assert_limits(path, samples, lim, plan, jerk=False)


def test_short_line_does_not_reach_feed():
    path = AnalyticPath([Line((0, 0, 0), (0, 0, 1.0))])
    samples = path.samples(400.0, ds_mm=0.02)
    plan = plan_feed(samples, limits())
    v_peak = scurve_reachable_speed_mm_s(0.0, 0.5, A, J)
    assert v_peak < 400.0
    assert_time(plan, 2 * scurve_time_s(v_peak, A, J))


def _axis_circle_time(radius, share_a, turns):
    """∫ ds / v_lim on a circle in XY: v_lim = sqrt(share·a·R / max(|cos θ|, |sin θ|))."""
    quarter = quad(lambda th: np.sqrt(np.cos(th)), 0.0, np.pi / 4)[0] * 2
    return turns * 4 * quarter * np.sqrt(radius / share_a)


def test_circle_centripetal_limited():
    # 25 turns of R = 20 mm: per-axis centripetal limit v²·|K_i| <= c·a_i binds everywhere
    c, radius, turns = 0.5, 20.0, 25
    lim = limits(c=c, j=1e7)
    path = AnalyticPath([Helix((0, 0, 0), radius, -np.pi / 2, turns * 2 * np.pi)])
    samples = path.samples(5000.0, ds_mm=0.2, block_mm=2.0)
    vl = velocity_limit(samples, lim)
    k = np.argmin(np.abs(samples.s_mm - (10 * np.pi * radius + np.pi * radius / 2)))  # θ = 0
    assert vl.v_mm_s[k] == pytest.approx(np.sqrt(c * A * radius), rel=1e-3)
    assert vl.reason[k] == LimitReason.CENTRIPETAL_ACCEL and vl.axis[k] == 0
    v0 = np.sqrt(c * A * radius)  # speed at the start/end (tangent along X, K along Y)
    a_path = (1 - c) * A
    transient = 2 * (v0 / (2 * a_path) + a_path / (2 * lim.j_max_mm_s3[0]))
    expected = _axis_circle_time(radius, c * A, turns) + transient
    for profile in (Profile.SOFT, Profile.BRISK):
        plan = plan_feed(samples, lim, profile)
        assert_time(plan, expected)
    assert_limits(path, samples, lim, plan, jerk=False)
    assert_above_reference(samples, lim, plan)


def test_circle_feed_limited():
    c, radius = 0.5, 50.0
    lim = limits(c=c)
    path = AnalyticPath([Helix((0, 0, 0), radius, -np.pi / 2, 2 * np.pi)])
    samples = path.samples(100.0, ds_mm=0.05, block_mm=0.5)
    plan = plan_feed(samples, lim)
    # start and end run along X; a_path = (1 - c)·a there
    assert_time(plan, rest_to_rest_s(path.length_mm, 100.0, (1 - c) * A, (1 - c) * J))
    assert_limits(path, samples, lim, plan)
    assert_above_reference(samples, lim, plan)


@pytest.mark.parametrize("profile", [Profile.SOFT, Profile.BRISK])
def test_lookahead_sets_the_speed_on_short_blocks(profile):
    block, n_blocks, length = 0.1, 8, 40.0
    lim = limits(lookahead=n_blocks)
    path = AnalyticPath([Line((0, 0, 0), (length, 0, 0))])
    samples = path.samples(500.0, ds_mm=0.025, block_mm=block)

    def brake(d):  # exact rest-to-rest braking speed from (v, a = 0) over d
        if profile is Profile.BRISK:
            return np.sqrt(2 * A * d)
        return float(scurve_reachable_speed_mm_s(0.0, d, A, J))

    v_lo, v_hi = brake((n_blocks - 1) * block), brake(n_blocks * block)
    vl = velocity_limit(samples, lim, profile)
    mid = (samples.s_mm > 5) & (samples.s_mm < length - 5)
    assert np.all(vl.reason[mid] == LimitReason.LOOKAHEAD)
    assert np.min(vl.v_mm_s[mid]) == pytest.approx(v_lo, rel=1e-6)
    plan = plan_feed(samples, lim, profile)
    t = np.linspace(0, plan.duration_s, 20001)
    s, v, _, _ = plan.sample(t)
    inner = (s > 5) & (s < length - 5)
    assert np.min(v[inner]) >= v_lo * 0.995 and np.max(v[inner]) <= v_hi * (1 + 1e-6)
    # bounds on the time: cruise between the two braking speeds, plus one start and one stop
    if profile is Profile.BRISK:
        ramps = v_hi / A
    else:
        ramps = 2 * scurve_time_s(v_hi, A, J) - 2 * scurve_distance_mm(0, v_hi, A, J) / v_hi
    assert length / v_hi <= plan.duration_s <= length / v_lo + ramps + IPO_S
    assert_limits(path, samples, lim, plan, jerk=profile is Profile.SOFT)
    assert_above_reference(samples, lim, plan)


def test_tiny_and_long_blocks_mixed():
    # a 1 µm block between long ones, a 5 µm sample step: ruckig and the passes stay sane
    path = AnalyticPath([Line((0, 0, 0), (10, 0, 0)), Line((10, 0, 0), (10.001, 0, 0)),
                         Line((10.001, 0, 0), (10.001, 8, 0))])
    samples = path.samples(np.array([200.0, 5.0, 150.0]), ds_mm=0.005)
    lim = limits(c=0.3, lookahead=3)
    for profile in (Profile.SOFT, Profile.BRISK):
        plan = plan_feed(samples, lim, profile)
        assert_limits(path, samples, lim, plan, jerk=profile is Profile.SOFT)
        assert_above_reference(samples, lim, plan)


@pytest.mark.parametrize("turn_deg, factor", [(90.0, 1.0), (30.0, 1.2)])
def test_corner_knee_speed(turn_deg, factor):
    # legs at -θ/2 and +θ/2 from X: both legs have a_path = a/cos(θ/2), ΔT = (0, 2·sin(θ/2), 0)
    half = np.radians(turn_deg) / 2
    leg, feed = 20.0, 100.0
    corner = leg * np.array([np.cos(half), -np.sin(half), 0.0])
    end = corner + leg * np.array([np.cos(half), np.sin(half), 0.0])
    path = AnalyticPath([Line((0, 0, 0), tuple(corner)), Line(tuple(corner), tuple(end))])
    samples = path.samples(feed, ds_mm=0.05)
    lim = limits(max_accel_ovl_factor=factor)
    v_knee = factor * A * IPO_S / (2 * np.sin(half))
    vl = velocity_limit(samples, lim)
    k = samples.index_of(samples.knee_s_mm, "knee")[0]
    assert vl.v_mm_s[k] == pytest.approx(v_knee) and vl.reason[k] == LimitReason.KNEE
    plan = plan_feed(samples, lim)
    s, v, _, _ = plan.sample(np.linspace(0, plan.duration_s, 200001))
    assert np.interp(leg, s, v) == pytest.approx(v_knee, rel=1e-3)
    a_leg, j_leg = A / np.cos(half), J / np.cos(half)
    t_up, t_down = scurve_time_s(feed, a_leg, j_leg), scurve_time_s(feed - v_knee, a_leg, j_leg)
    d_up, d_down = 0.5 * feed * t_up, 0.5 * (feed + v_knee) * t_down
    per_leg = (leg - d_up - d_down) / feed + t_up + t_down
    assert_time(plan, 2 * per_leg)
    assert_limits(path, samples, lim, plan)
    assert_above_reference(samples, lim, plan)


@pytest.mark.xfail(strict=True, reason="known gap: with a jerk of 1e9 the SOFT plan (a = 0 at every critical "
                   "point it inserts on the varying v_lim of the half circle, one acceleration per phase) is "
                   "4 % slower than BRISK (1.056x and 1.014x the toppra bound)")
def test_soft_approaches_brisk_when_jerk_is_huge():
    lim = limits(j=1e9)
    path = AnalyticPath([Line((0, 0, 0), (20, 0, 0)), Helix((20, 10, 0), 10.0, -np.pi / 2, np.pi),
                         Line((20, 20, 0), (0, 20, 0))])
    samples = path.samples(300.0, ds_mm=0.05, block_mm=0.5)
    soft = plan_feed(samples, lim, Profile.SOFT)
    brisk = plan_feed(samples, lim, Profile.BRISK)
    assert soft.duration_s == pytest.approx(brisk.duration_s, rel=0.005)
    assert_above_reference(samples, lim, brisk)
