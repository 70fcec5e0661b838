"""Feed planner benchmark (run on demand: ``python tests/benchmarks/bench_planner.py``).

1. Quality: a smooth curvy 3-D path of 2000 short blocks (353 mm, F = 80 mm/s, a = 3 m/s²,
   j = 50 m/s³ per axis, the DOMAIN.md §5 setting): cycle time / toppra lower bound, and the
   set-point limit ratios (finite differences, 1.0 = at the limit) for the exact split and the
   MD20602/MD20603 shares.  Target (exact): ratio <= 1.05 with no violation.
2. Speed: long programs (100k blocks of 0.2 mm at F = 80 mm/s, straight and gently curved):
   time of plan_feed (best of three, wall and process CPU), and the real-time factor cycle
   time / CPU time.
   Target >= 1000× on one core.  A CAM-style polyline with a binding knee at every joint shows
   the worst case (many critical points, one rise-cruise-fall piece per block, closed form).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from controller.ipo.setpoints import interpolate
from controller.planner import PlannerLimits, Profile, plan_feed
from tests.support.analytic_paths import AnalyticPath, Curvy, Line, PolylinePath, setpoint_limit_ratios
from controller.planner.reference import reference_time

FEED = 80.0


def machine(c: float, split: str, lookahead: int = 100) -> PlannerLimits:
    return PlannerLimits(
        v_max_mm_s=(500.0,) * 3, a_max_mm_s2=(3000.0,) * 3, j_max_mm_s3=(50000.0,) * 3,
        max_path_jerk_mm_s3=50000.0, curv_effect_on_path_accel=c, curv_effect_on_path_jerk=c, accel_split=split,
        max_accel_ovl_factor=1.2, ipo_cycle_s=0.001, chord_tolerance_mm=0.001,
        lookahead_blocks=lookahead,
    )


def curvy_path(length_mm: float = 353.0, amp: float = 0.2) -> AnalyticPath:
    """Planar curve tilted in 3-D, curvature κ(s) = Σ A·sin(2πs/λ + φ), radii down to ~3 mm."""
    return AnalyticPath([Curvy(
        start=(0.0, 0.0, 0.0), length=length_mm, heading_rad=0.3, kappa0=0.0,
        amp=(amp, amp / 2, amp / 3), omega=(2 * np.pi / 60, 2 * np.pi / 25, 2 * np.pi / 15),
        phase=(0.0, 1.0, 2.0), e1=(1.0, 0.0, 0.0), e2=(0.0, np.cos(0.5), np.sin(0.5)),
    )])


def quality(ds_mm: float) -> None:
    path = curvy_path()
    samples = path.samples(FEED, ds_mm=ds_mm, block_mm=353.0 / 2000)
    print(f"curvy path: {samples.length_mm:.1f} mm, {samples.block_end_s_mm.size} blocks, "
          f"{samples.s_mm.size} samples, F = {FEED} mm/s")
    print(f"{'split':>9} {'c':>4} {'profile':>7} {'cycle s':>8} {'toppra s':>8} {'ratio':>6} "
          f"{'v/vmax':>6} {'a/amax':>6} {'j/jmax':>6} {'pieces':>7} {'wall s':>6}")
    for split, c in (("exact", 0.0), ("md20602", 0.5), ("md20602", 0.7)):
        lim = machine(c, split)
        ref = reference_time(samples, lim)
        for profile in (Profile.SOFT, Profile.BRISK):
            t0 = time.perf_counter()
            plan = plan_feed(samples, lim, profile)
            wall = time.perf_counter() - t0
            r = setpoint_limit_ratios(interpolate(plan, path.position_at, lim.ipo_cycle_s), lim)
            jerk = r["jerk"] if profile is Profile.SOFT else float("nan")
            print(f"{split:>9} {c:4.1f} {profile.name:>7} {plan.duration_s:8.3f} {ref.reference_time_s:8.3f} "
                  f"{plan.duration_s / ref.reference_time_s:6.3f} {r['velocity']:6.3f} {r['accel']:6.3f} "
                  f"{jerk:6.3f} {plan.t0_s.size:7d} {wall:6.3f}")


def cam_polyline(n_blocks: int, block_mm: float, turn_deg: float = 3.0) -> PolylinePath:
    """CAM-style polyline: every block turns by ±turn_deg, a knee at every joint (3° at
    F = 80 mm/s binds the knee rule at every joint: the worst case, one critical point per block)."""
    rng = np.random.default_rng(1)
    heading = np.cumsum(rng.choice([-1.0, 1.0], n_blocks) * np.radians(turn_deg))
    steps = block_mm * np.column_stack([np.cos(heading), np.sin(heading), np.zeros(n_blocks)])
    return PolylinePath(np.vstack([np.zeros(3), np.cumsum(steps, axis=0)]))


def _fields(samples):
    names = [f for f in samples.__dataclass_fields__ if samples.__dataclass_fields__[f].init]
    return {name: getattr(samples, name) for name in names}


def speed(n_blocks: int, block_mm: float, ds_mm: float) -> None:
    length = n_blocks * block_mm
    cases = {
        "straight": AnalyticPath([Line((0.0, 0.0, 0.0), (length, 0.0, 0.0))]),
        "gentle curve": curvy_path(length, amp=0.01),
        "CAM polyline": cam_polyline(n_blocks, block_mm),
    }
    lim = machine(0.0, "exact")
    for name, path in cases.items():
        if isinstance(path, PolylinePath):
            samples = path.samples(FEED, ds_mm=ds_mm)
        else:
            samples = path.samples(FEED, ds_mm=ds_mm, block_mm=block_mm)
        t0 = time.perf_counter()
        samples = type(samples)(**_fields(samples))  # the stage boundary: validation, indices
        wall_samples = time.perf_counter() - t0
        for profile in (Profile.SOFT, Profile.BRISK):
            wall = cpu = np.inf
            for _ in range(3):  # best of three; CPU time too, as the machine may be shared
                t0, c0 = time.perf_counter(), time.process_time()
                plan = plan_feed(samples, lim, profile)
                wall = min(wall, time.perf_counter() - t0)
                cpu = min(cpu, time.process_time() - c0)
            t1 = time.perf_counter()
            traj = interpolate(plan, path.position_at, lim.ipo_cycle_s)
            wall_ipo = time.perf_counter() - t1
            print(f"{name:>13} {profile.name:>5}: {n_blocks} blocks, {samples.s_mm.size} samples "
                  f"(PathSamples {wall_samples:5.3f} s), cycle {plan.duration_s:7.2f} s, "
                  f"plan wall {wall:6.3f} s "
                  f"cpu {cpu:6.3f} s -> {plan.duration_s / cpu:5.0f}x real time; interpolate "
                  f"{traj.t_s.size} set-points in {wall_ipo:5.2f} s (incl. the test path's r(s))")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ds", type=float, default=0.05, help="sample spacing of the quality path, mm")
    parser.add_argument("--blocks", type=int, default=100_000)
    parser.add_argument("--block-mm", type=float, default=0.2)
    parser.add_argument("--skip-speed", action="store_true")
    args = parser.parse_args()
    quality(args.ds)
    if not args.skip_speed:
        speed(args.blocks, args.block_mm, ds_mm=args.block_mm)


if __name__ == "__main__":
    main()
