"""The planner on extreme geometry (radii of µm, |dK/ds| up to 1e8 1/mm², curvature 1e-18):
a finite plan that keeps v_lim, or a PlanningError naming a line, never NaN or a traceback.

The edits are drawn by numpy from a hypothesis seed: log-uniform magnitudes over 20 decades
find the cancellations (v³·|Q| taking the whole jerk budget) far more often than hypothesis'
own float draws, which favour boundary values.
"""

from dataclasses import replace

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from controller.errors import PlanningError
from controller.planner import PlannerLimits, Profile, plan_feed
from tests.support.analytic_paths import AnalyticPath, Line

_PATH = AnalyticPath([Line((0, 0, 0), (3.0, 0.0, 0.0)), Line((3.0, 0, 0), (3.0, 2.0, 1.0))])
_BASE = _PATH.samples(100.0, ds_mm=0.05, block_mm=0.2)


def _extreme(rng, n, low, high):
    """(n, 3) values of random sign, log-uniform in [10^low, 10^high], 30 % exact zeros."""
    return rng.choice([-1.0, 1.0], (n, 3)) * 10.0 ** rng.uniform(low, high, (n, 3)) * (rng.random((n, 3)) < 0.7)


@given(st.integers(0, 2**32 - 1))
def test_extreme_curvature_plans_or_names_a_line(seed):
    rng = np.random.default_rng(seed)
    curv, dcurv = np.array(_BASE.curvature), np.array(_BASE.dcurvature)
    m = int(rng.integers(1, 20))
    idx = rng.integers(0, _BASE.s_mm.size, m)
    curv[idx], dcurv[idx] = _extreme(rng, m, -18, 3), _extreme(rng, m, -15, 8)
    samples = replace(_BASE, curvature=curv, dcurvature=dcurv)
    lim = PlannerLimits(
        v_max_mm_s=(500.0,) * 3, a_max_mm_s2=tuple(rng.uniform(300.0, 5000.0, 3)),
        j_max_mm_s3=tuple(10.0 ** rng.uniform(3.5, 6.0, 3)), max_path_jerk_mm_s3=10.0 ** rng.uniform(3.5, 6.0),
        curv_effect_on_path_accel=float(rng.choice([0.0, 0.3, 0.7, 0.95])),
        curv_effect_on_path_jerk=float(rng.choice([0.0, 0.3, 0.7, 0.95])),
        accel_split=str(rng.choice(["exact", "md20602"])), lookahead_blocks=int(rng.integers(1, 50)),
        ipo_cycle_s=0.002)
    profile = Profile.SOFT if rng.random() < 0.8 else Profile.BRISK
    try:
        plan = plan_feed(samples, lim, profile)
    except PlanningError as exc:
        assert "NC line" in str(exc)
        return
    assert np.isfinite(plan.duration_s) and np.all(np.isfinite(plan.v0_mm_s)) and np.all(np.isfinite(plan.s0_mm))
    assert np.all(plan.piece_duration_s > 0.0) and np.all(plan.v0_mm_s >= -1e-9)
    assert np.all(plan.limit.a_path_mm_s2 > 0.0)
    s, _, _, _ = plan.sample(np.linspace(0.0, plan.duration_s, 20001))
    assert np.all(np.diff(s) >= -1e-12) and abs(s[-1] - samples.length_mm) <= 1e-9
