"""Feed planner invariants on random paths and limits (hypothesis).

For every plan: set-point axis velocity, acceleration and (SOFT) jerk by finite differences
within 0.5 % of the limits (knee cycles judged by the knee rule), s(t) never decreasing,
ending at rest at L, not faster than the programmed feed allows, and (smooth paths, c > 0)
never faster than the toppra acceleration-limited optimum.  Both splits: "exact" (no shares) and
"md20602" with c, c_j > 0 (the shares keep the sums within the limits).
"""

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from controller.ipo.setpoints import interpolate
from controller.planner import PlannerLimits, Profile, plan_feed
from tests.support.analytic_paths import AnalyticPath, Curvy, Line, setpoint_limit_ratios
from controller.planner.reference import reference_time

TOL = 1.005


@st.composite
def planner_limits(draw, c_min=0.1) -> PlannerLimits:
    axes = lambda lo, hi: tuple(draw(st.floats(lo, hi)) for _ in range(3))  # noqa: E731
    return PlannerLimits(
        v_max_mm_s=axes(100.0, 1000.0),
        a_max_mm_s2=axes(500.0, 5000.0),
        j_max_mm_s3=axes(5e3, 2e5),
        max_path_jerk_mm_s3=draw(st.floats(5e3, 1e6)),
        curv_effect_on_path_accel=draw(st.floats(c_min, 0.9)),
        curv_effect_on_path_jerk=draw(st.floats(c_min, 0.9)),
        accel_split=draw(st.sampled_from(["exact", "exact", "md20602"])),
        max_accel_ovl_factor=draw(st.floats(0.5, 1.5)),
        ipo_cycle_s=draw(st.sampled_from([0.001, 0.002, 0.004])),
        chord_tolerance_mm=draw(st.floats(0.001, 0.05)),
        lookahead_blocks=draw(st.integers(2, 50)),
    )


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


@st.composite
def curvy_paths(draw) -> AnalyticPath:
    raw = np.array([draw(st.floats(-1, 1)) for _ in range(3)])
    assume(np.linalg.norm(raw) > 0.1)
    e1 = _unit(raw)
    helper = np.eye(3)[np.argmin(np.abs(e1))]
    e2 = _unit(np.cross(e1, helper))
    n = draw(st.integers(1, 3))
    return AnalyticPath([Curvy(
        start=(0.0, 0.0, 0.0), length=draw(st.floats(3.0, 40.0)),
        heading_rad=draw(st.floats(0.0, 6.3)), kappa0=draw(st.floats(-0.1, 0.1)),
        amp=tuple(draw(st.floats(0.0, 0.3)) for _ in range(n)),
        omega=tuple(2 * np.pi / draw(st.floats(4.0, 60.0)) for _ in range(n)),
        phase=tuple(draw(st.floats(0.0, 6.3)) for _ in range(n)),
        e1=tuple(e1), e2=tuple(e2),
    )])


@st.composite
def polylines(draw) -> AnalyticPath:
    pts = [np.zeros(3)]
    for _ in range(draw(st.integers(1, 5))):
        step = np.array([draw(st.floats(-1, 1)) for _ in range(3)])
        assume(np.linalg.norm(step) > 0.1)
        pts.append(pts[-1] + _unit(step) * draw(st.floats(0.3, 15.0)))
    return AnalyticPath([Line(tuple(a), tuple(b)) for a, b in zip(pts[:-1], pts[1:])])


def _check(path, samples, lim, profile):
    plan = plan_feed(samples, lim, profile)
    traj = interpolate(plan, path.position_at, lim.ipo_cycle_s)
    ratios = setpoint_limit_ratios(traj, lim, knee_s_mm=samples.knee_s_mm)
    assert ratios["velocity"] <= TOL and ratios["accel"] <= TOL and ratios["knee_accel"] <= TOL, ratios
    if profile is Profile.SOFT:
        assert ratios["jerk"] <= TOL, ratios
    assert np.all(np.diff(traj.s_mm) >= -1e-12)
    assert abs(traj.s_mm[-1] - samples.length_mm) <= 1e-9 and traj.feed_mm_s[-1] == 0.0
    assert np.all(plan.piece_duration_s > 0.0) and np.all(plan.v0_mm_s >= -1e-9)
    assert plan.duration_s >= samples.length_mm / np.max(samples.feed_mm_s) * (1 - 1e-9)
    return plan


@given(curvy_paths(), planner_limits(), st.floats(10.0, 300.0), st.floats(0.1, 2.0),
       st.sampled_from([Profile.SOFT, Profile.BRISK]))
def test_limits_on_smooth_paths(path, lim, feed, block_mm, profile):
    samples = path.samples(feed, ds_mm=0.05, block_mm=block_mm)
    plan = _check(path, samples, lim, profile)
    ref = reference_time(samples, lim)
    assert ref.reference_time_s <= plan.duration_s * (1 + 1e-6)


@given(polylines(), planner_limits(), st.floats(10.0, 300.0), st.booleans(),
       st.sampled_from([Profile.SOFT, Profile.BRISK]))
def test_limits_on_polylines_with_knees_and_stops(path, lim, feed, stops, profile):
    samples = path.samples(feed, ds_mm=0.05, block_mm=1.0, stops_at_segment_ends=stops)
    plan = _check(path, samples, lim, profile)
    for s_stop in samples.stop_s_mm:  # exact stops: a piece starts there at rest
        k = np.argmin(np.abs(plan.s0_mm - s_stop))
        assert abs(plan.s0_mm[k] - s_stop) <= 1e-9 and abs(plan.v0_mm_s[k]) <= 1e-9


@given(curvy_paths(), planner_limits(), st.floats(10.0, 300.0))
def test_more_acceleration_never_slows_brisk(path, lim, feed):
    from dataclasses import replace

    samples = path.samples(feed, ds_mm=0.05, block_mm=0.5)
    slow = plan_feed(samples, lim, Profile.BRISK)
    fast = plan_feed(samples, replace(lim, a_max_mm_s2=tuple(2 * a for a in lim.a_max_mm_s2)), Profile.BRISK)
    assert fast.duration_s <= slow.duration_s * (1 + 1e-9)
