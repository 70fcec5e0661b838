"""Optimality benchmark (issue 13): vcnc's SOFT cycle time against the jerk-limited optimum.

Run on demand: ``python tests/benchmarks/bench_optimality.py [--only NAME ...]``.

For each smooth curvy path (``tests/support/optimality_paths.py``, and the paper's test piece in
``programs/``) at a = 3 m/s², j = 50 m/s³ per axis and along the path, F4800, IPO 1 ms
(:data:`OVERRIDES` on kx10):

* the independent reference (``tests/benchmarks/jerk_reference.py``): its time, its own limit
  ratios on 1 ms samples (``ref v a j pj``: axis velocity, acceleration, jerk, path jerk), and
  the time of its first LP (velocity and acceleration rows only: the jerk-free bound);
* vcnc's SOFT cycle time (``controller.simulate.simulate`` with the same overrides), the ratio
  vcnc / reference (acceptance: ≤ 1.05), and vcnc's largest per-axis ratio to v, a and j over
  every 1 ms set-point (backward differences of ``result.trajectory.pos_mm``, the machine at rest
  before t = 0 and after the end; acceptance: ≤ 1.005).  ``j joints out``: the same jerk ratio
  without the cycles whose difference window touches a joint between path elements (a knee,
  where the MD32310 rule lets the axis velocity jump and the reference stops instead, or a
  curvature jump such as line → spline, where MD32432 allows the transition jerk); the
  generated paths are one element each;
* the LP sizes and solve times (a second table).

Both tables are printed as Markdown rows.  ``--json FILE`` also writes every number.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path as FilePath

import numpy as np

from controller.nc import read_program
from controller.path import PathSettings, build_path
from controller.simulate import simulate
from machine_models import load_machine
from tests.benchmarks.common import machine as machine_text
from tests.benchmarks.jerk_reference import ReferenceLimits, ReferencePath, reference
from tests.support.optimality_paths import PROGRAMS, write_programs

ROOT = FilePath(__file__).resolve().parents[2]

#: The issue's setting on kx10: per-axis a = 3 m/s², j = 50 m/s³, path jerk 50 m/s³, IPO 1 ms
#: (the axis values are kx10's own today; they are set here so the benchmark keeps its meaning).
OVERRIDES = (
    "controller.ipo_cycle_s=0.001",
    "controller.max_path_jerk_mm_s3=50000",
    *(f"axes.{a}.max_accel_mm_s2=3000" for a in "xyz"),
    *(f"axes.{a}.max_jerk_mm_s3=50000" for a in "xyz"),
)

TESTPIECES = {
    "testpiece_cspline": ROOT / "programs" / "testpiece_cspline.mpf",
    "testpiece_bspline": ROOT / "programs" / "testpiece_bspline.mpf",
}


def setpoint_ratios(pos_mm: np.ndarray, cycle_s: float, limits: ReferenceLimits,
                    skip: np.ndarray | None = None) -> dict[str, float]:
    """Largest |v_i|/v_i, |a_i|/a_i, |j_i|/j_i over cycles and axes of set-points (C, 3) mm,
    by backward differences over one cycle with the machine at rest before the first row and
    after the last one.  ``skip`` (C,) bool: cycles left out of the jerk ratio."""
    x = np.vstack([np.repeat(pos_mm[:1], 3, axis=0), pos_mm, np.repeat(pos_mm[-1:], 3, axis=0)])
    vel = np.diff(x, axis=0)[2:] / cycle_s
    acc = np.diff(x, 2, axis=0)[1:] / cycle_s ** 2
    jerk = np.diff(x, 3, axis=0) / cycle_s ** 3
    if skip is not None:
        skip = np.concatenate([skip, np.zeros(3, bool)])
    j = np.max(np.abs(jerk) / limits.j_axis_mm_s3, axis=1)
    return {
        "velocity": float(np.max(np.abs(vel) / limits.v_axis_mm_s)),
        "acceleration": float(np.max(np.abs(acc) / limits.a_axis_mm_s2)),
        "jerk": float(j.max()),
        "jerk_without_joints": float(j[~skip].max()) if skip is not None else float(j.max()),
    }


def joint_cycles(s_mm: np.ndarray, joint_s_mm: np.ndarray) -> np.ndarray:
    """(C,) bool: cycles whose 3-cycle difference window reaches a joint at ``joint_s_mm``."""
    skip = np.zeros(s_mm.size, bool)
    for s_k in joint_s_mm:
        c = int(np.searchsorted(s_mm, s_k))
        skip[max(c - 1, 0): c + 4] = True
    return skip


def run_case(name: str, program: FilePath, grid_mm: float, with_vcnc: bool, verbose: bool) -> dict:
    mach = load_machine("kx10", OVERRIDES)
    path = build_path(read_program(program).blocks, PathSettings.from_machine(mach))
    limits = ReferenceLimits.from_machine(mach)
    rp = ReferencePath.from_path(path, limits)
    t0 = time.perf_counter()
    ref = reference(rp, mach, grid_mm, progress=print if verbose else None)
    ref_wall = time.perf_counter() - t0
    out = {"name": name, "program": str(program), "length_mm": path.length_mm, "reference_time_s": ref.time_s,
           "acceleration_only_time_s": ref.steps[0].time_s,
           "reference_check": ref.check, "reference_converged": ref.converged,
           "reference_iterations": ref.iterations, "reference_refinements": ref.refinements,
           "reference_wall_s": ref_wall, "rests": int(rp.rest_s_mm.size),
           "lp_steps": [vars(step) for step in ref.steps]}
    if with_vcnc:
        t0 = time.perf_counter()
        result = simulate(program, mach)
        vcnc_wall = time.perf_counter() - t0
        if result.stride != 1:
            raise RuntimeError(f"{name}: the trajectory keeps every {result.stride}th cycle only")
        traj = result.trajectory
        jt = path.joint_table
        knees = int(np.count_nonzero(~np.asarray(jt.tangent_continuous)))
        ratios = setpoint_ratios(traj.pos_mm, traj.cycle_s, limits, joint_cycles(traj.s_mm, np.asarray(jt.s_mm)))
        cycle = float(result.metrics["cycle_time_s"])
        out.update(vcnc_time_s=cycle, ratio=cycle / ref.time_s, vcnc_ratios=ratios, vcnc_wall_s=vcnc_wall,
                   vcnc_limit_violations=result.metrics.get("limit_violations"), knees=knees,
                   joints=int(jt.s_mm.size))
    return out


def quality_row(r: dict) -> str:
    c = r["reference_check"]
    ref = (f"{c['velocity']:.3f} {c['acceleration']:.3f} {c['jerk']:.4f} {c['path_jerk']:.4f}"
           + ("" if r["reference_converged"] else " (not converged)"))
    if "vcnc_time_s" in r:
        v = r["vcnc_ratios"]
        vc = (f"| {r['vcnc_time_s']:.4f} | **{r['ratio']:.3f}** | {v['velocity']:.3f} {v['acceleration']:.3f} "
              f"{v['jerk']:.3f} | {v['jerk_without_joints']:.3f} |")
    else:
        vc = "| – | – | – | – |"
    return (f"| {r['name']} | {r['length_mm']:.1f} | {r['acceleration_only_time_s']:.4f} | "
            f"{r['reference_time_s']:.4f} | {ref} {vc}")


def lp_row(r: dict) -> str:
    steps = r["lp_steps"]
    first, last = steps[0], steps[-1]
    jerk_steps = steps[1:]
    mean = np.mean([s["solve_s"] for s in jerk_steps]) if jerk_steps else float("nan")
    return (f"| {r['name']} | {r['rests']} | {first['cols']} → {last['cols']} | {last['rows']} | {last['nonzeros']} | "
            f"{r['reference_iterations']} ({r['reference_refinements']} refinements) | "
            f"{first['solve_s']:.2f} | {mean:.2f} | {max(s['solve_s'] for s in steps):.2f} | "
            f"{r['reference_wall_s']:.1f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    names = [*PROGRAMS, *TESTPIECES]
    parser.add_argument("--only", nargs="+", choices=names, help="paths to run (default: all)")
    parser.add_argument("--grid", type=float, default=0.05, help="nominal reference grid, mm")
    parser.add_argument("--skip-vcnc", action="store_true", help="the reference only")
    parser.add_argument("--verbose", action="store_true", help="print every LP step")
    parser.add_argument("--json", type=FilePath, help="write every number to this file")
    args = parser.parse_args()
    chosen = args.only or names
    print(f"machine: {machine_text()}; kx10 with {' '.join(OVERRIDES)}")
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        files = write_programs(FilePath(tmp), [n for n in chosen if n in PROGRAMS])
        files.update({n: TESTPIECES[n] for n in chosen if n in TESTPIECES})
        for name in chosen:
            results.append(run_case(name, files[name], args.grid, not args.skip_vcnc, args.verbose))
            print(quality_row(results[-1]), flush=True)
    print()
    print("| path | mm | v, a only s | reference s | ref v a j pj (1 ms) | vcnc SOFT s | vcnc/ref | "
          "vcnc v a j (1 ms) | j joints out |")
    print("| --- | ---: | ---: | ---: | --- | ---: | ---: | --- | ---: |")
    for r in results:
        print(quality_row(r))
    print()
    print("| path | rests | LP nodes first → last | rows (last) | nonzeros (last) | jerk LP steps | "
          "first LP s | mean jerk LP s | max LP s | reference wall s |")
    print("| --- | ---: | --- | ---: | ---: | --- | ---: | ---: | ---: | ---: |")
    for r in results:
        print(lp_row(r))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=float))


if __name__ == "__main__":
    main()
