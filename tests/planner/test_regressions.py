"""Planner regressions from real programs: extreme curvature, tight splines, the piece solver's safety net."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from controller.planner import LimitReason, PlannerLimits, Profile, plan_feed, velocity_limit
from tests.support.analytic_paths import AnalyticPath, Line
from controller.nc import read_program
from controller.path import PathSettings, build_path
from controller.planner import path_samples
from machine_models import load_machine
from controller.planner import pieces
from controller.simulate import simulate

DATA = Path(__file__).resolve().parents[1] / "data" / "planner"

LIM = PlannerLimits(v_max_mm_s=(500.0,) * 3, a_max_mm_s2=(3000.0,) * 3, j_max_mm_s3=(50000.0,) * 3,
                    max_path_jerk_mm_s3=40000.0, curv_effect_on_path_accel=0.7, lookahead_blocks=100,
                    chord_tolerance_mm=0.001, ipo_cycle_s=0.002, max_accel_ovl_factor=1.2)


def _program_samples(name: str, overrides=()):

    machine = load_machine("kx10", list(overrides))
    path = build_path(read_program(DATA / name).blocks, PathSettings.from_machine(machine))
    samples = path_samples(path, machine)
    return samples, PlannerLimits.from_machine(machine)


def _speed_at_samples(plan, samples):
    t = np.linspace(0.0, plan.duration_s, 200_001)
    s, v, _, _ = plan.sample(t)
    return np.interp(samples.s_mm, s, v)


def test_jerk_cap_dominated_by_q_keeps_path_acceleration():
    """|K| -> 0 with large |Q| (an inflection of a tight spline): v_lim³·|Q| uses the whole
    jerk budget and the cross-term budget (share·j - v³·|Q|)/(3·v·|K|) cancels to 0; the
    path acceleration must keep its floor (it was 0 and the pieces became NaN)."""
    path = AnalyticPath([Line((0, 0, 0), (10.0, 0.0, 0.0))])
    smp = path.samples(200.0, ds_mm=0.05, block_mm=0.5)
    tan, curv, dcurv = (np.array(x) for x in (smp.tangent, smp.curvature, smp.dcurvature))
    # three samples of the compensated B-spline test piece (NC lines 415-416), bit for bit
    tan[50:53] = [[-0.9996813073964106, 0.0, -0.025244477459504998],
                  [-0.9996813073964105, 0.0, -0.025244477459504724],
                  [-0.999106337022208, 0.0, -0.04226733161752944]]
    curv[50:53] = [[-7.202782937473189e-17, 0.0, 2.8523020432373446e-15],
                   [0.0, 0.0, -9.826763510989886e-18],
                   [0.0067497377938879315, 0.0, -0.15954888906009992]]
    dcurv[50:53] = [[3.6579632571641525e-15, 0.0, -2.8349215243022183e-14],
                    [0.0432042184988104, 0.0, -1.7108870525529134],
                    [0.05119264691081477, 0.0, -0.6067449729024721]]
    smp = replace(smp, tangent=tan, curvature=curv, dcurvature=dcurv)
    for split in ("exact", "md20602"):
        lim = replace(LIM, accel_split=split)
        vl = velocity_limit(smp, lim)
        assert np.all(vl.a_path_mm_s2 > 0.0) and np.all(vl.j_path_mm_s3 > 0.0)
        plan = plan_feed(smp, lim)
        assert np.isfinite(plan.duration_s) and np.all(np.isfinite(plan.s0_mm))


@pytest.mark.parametrize("c", [0.0, 0.7])
def test_compensated_bspline_testpiece_plans(c):
    """The compensated B-spline test piece (radii down to 4 µm, |Q| up to 6.6e6 1/mm²) plans:
    it crashed with 'piece 99 reverses or misses its end (end error nan mm)'."""
    samples, lim = _program_samples("testpiece_bspline_comp025.mpf",
                                    [f"controller.curv_effect_on_path_accel={c}"])
    assert np.max(np.abs(samples.curvature)) > 100.0 and np.max(np.abs(samples.dcurvature)) > 1e6
    plan = plan_feed(samples, lim, Profile.SOFT)
    assert np.isfinite(plan.duration_s) and plan.duration_s > samples.length_mm / np.max(samples.feed_mm_s)
    assert np.all(plan.piece_duration_s > 0.0) and np.all(plan.v0_mm_s >= -1e-9)
    v = _speed_at_samples(plan, samples)
    v_lim = plan.limit.v_mm_s
    assert np.all(v <= v_lim * (1 + 1e-3) + 1e-3)
    tight = np.argmax(np.linalg.norm(samples.curvature, axis=1))
    assert v[tight] < 5.0  # the 4 µm corners are taken very slowly, and that is right


def _line_samples():
    path = AnalyticPath([Line((0, 0, 0), (5.0, 0.0, 0.0)), Line((5.0, 0.0, 0.0), (5.0, 5.0, 0.0))])
    return path.samples(100.0, ds_mm=0.05, block_mm=0.5)


def test_ruckig_takes_over_a_failed_closed_form(monkeypatch):
    """The closed-form piece solver is checked row by row; a row that does not end where it
    should is re-solved by ruckig (the safety net), and the plan is the same."""

    smp = _line_samples()
    good = plan_feed(smp, LIM)
    real = pieces.solve_peak

    def sloppy(prof, rows, d, *args):
        real(prof, rows, d, *args)
        prof.p[rows, 7] += 1e-3  # every piece misses its end

    monkeypatch.setattr(pieces, "solve_peak", sloppy)
    plan = plan_feed(smp, LIM)
    assert plan.duration_s == pytest.approx(good.duration_s, rel=1e-9)


#: The first 18 blocks of programs/testpiece_linear.mpf: a G0 approach, then 0.98 mm G1 blocks in
#: G64 SOFT whose knees are capped by the knee jerk (MD32432) and share their third differences.
KNEE_RUN = """N10 G17 G90 G710 G94
N20 SOFT G64
N40 G0 X-5.0000 Y0.0000 Z17
N50 G1 Z3.7239 F4800
N60 X0.0000
""" + "".join(f"X{x:.4f} Y0 Z{z:.4f}\n" for x, z in (
    (0.98, 3.8942), (1.96, 4.0800), (2.94, 4.2758), (3.9099, 4.4754), (4.8799, 4.6781), (5.8499, 4.8824),
    (6.8199, 5.0875), (7.7899, 5.2922), (8.7599, 5.4952), (9.7299, 5.6941), (10.7099, 5.8869),
    (11.6898, 6.0663), (12.6698, 6.2264), (13.6598, 6.3615))) + "M30\n"


def test_a_longer_lookahead_is_never_slower_at_knee_jerk_caps():
    """The knee-jerk neighbourhood 3·T_ipo·v used the largest velocity limit of the whole range: once
    the look-ahead no longer cut the G0's rapid speed (17 blocks and more), every knee summed more
    neighbours and the run got slower (0.912 s → 0.948 s). It uses the knee's own bound now."""

    prog = read_program("knees.mpf", text=KNEE_RUN, dialect="sinumerik")
    times = [simulate(prog, "kx10", overrides=[f"controller.lookahead_blocks={n}"]).metrics for n in (5, 16, 17, 100)]
    cycle = [m["cycle_time_s"] for m in times]
    assert all(b <= a + 1e-9 for a, b in zip(cycle, cycle[1:])), cycle
    assert all(m["limit_violations"] == 0 for m in times)
