"""Optimality benchmark (issue 13): vcnc's SOFT cycle time against the jerk-limited optimum.

Run on demand: ``python tests/benchmarks/bench_optimality.py [--only NAME ...]``.

For each smooth curvy path (``tests/support/optimality_paths.py``, and the paper's test piece in
``programs/``) at a = 3 m/s², j = 50 m/s³ per axis and along the path, F4800, IPO 1 ms
(:data:`OVERRIDES` on kx10):

* the independent reference (``tests/benchmarks/jerk_reference.py``): its time, its own limit
  ratios on 1 ms samples (``ref v a j pj``: axis velocity, acceleration, jerk, path jerk), and
  the time of its first LP (velocity and acceleration rows only: the jerk-free bound);
* vcnc's SOFT motion time: its cycle time (``controller.simulate.simulate`` with the same
  overrides) without the event holds that have no motion (``dwell_time_s``: the spindle's start
  and stop on the test piece, 8 s of its cycle time since the machine cycle landed), the ratio
  vcnc / reference (acceptance: ≤ 1.05), and vcnc's largest per-axis ratio to v, a and j over
  every 1 ms set-point (backward differences of ``result.trajectory.pos_mm``, the machine at rest
  before t = 0 and after the end; acceptance: ≤ 1.005).  ``j joints out``: the same jerk ratio
  without the cycles whose difference window touches a joint between path elements (a knee,
  where the MD32310 rule lets the axis velocity jump and the reference stops instead, or a
  curvature jump such as line → spline, where MD32432 allows the transition jerk); the
  generated paths are one element each;
* the LP sizes and solve times (a second table).

Both tables are printed as Markdown rows; ``--markdown FILE`` writes them, ``--json FILE``
every number.

Measured (main at eb6944f: the exact-limits planner and the machine cycle; reference at s2b
f91dcec; 2 cores shared, load average 6–12, so the times in the second table are 2–4× a quiet
machine's; ``testpiece_section`` is the test piece's first 3 of 11 passes,
:func:`tests.support.optimality_paths.testpiece_section`; ``testpiece_bspline`` the whole one)::

    | path | mm | v, a only s | reference s | ref v a j pj feed (1 ms) | vcnc SOFT motion s (+ holds) | vcnc/ref | vcnc v a j (1 ms) | j joints out |
    | --- | ---: | ---: | ---: | --- | ---: | ---: | --- | ---: |
    | sine_cspline | 264.1 | 3.3225 | 3.3822 | 0.160 0.675 1.0004 1.0000 1.0000 | 3.8060 (+ 0.0) | **1.125** | 0.125 0.448 0.813 | 0.813 |
    | lobes_cspline | 352.4 | 4.4307 | 4.5038 | 0.160 0.623 1.0008 1.0000 1.0000 | 4.7590 (+ 0.0) | **1.057** | 0.160 0.396 0.991 | 0.991 |
    | lissajous_bspline | 234.0 | 2.9464 | 3.0055 | 0.160 0.626 1.0003 1.0000 1.0000 | 3.0680 (+ 0.0) | **1.021** | 0.160 0.491 0.932 | 0.932 |
    | testpiece_section | 310.1 | 4.0174 | 4.6810 | 0.303 0.891 1.0005 1.0013 1.0000 | 5.0210 (+ 8.0) | **1.073** | 0.303 0.892 8.631 | 1.000 |
    | testpiece_bspline | 995.9 | 12.8824 | 14.6457 | 0.303 0.891 1.0009 1.0014 1.0000 | 16.2100 (+ 8.0) | **1.107** | 0.303 0.892 9.179 | 1.056 |

    | path | rests | LP nodes first → last | rows (last) | nonzeros (last) | jerk LP steps | first LP s | mean jerk LP s | max LP s | reference wall s |
    | --- | ---: | --- | ---: | ---: | --- | ---: | ---: | ---: | ---: |
    | sine_cspline | 2 | 5344 → 16987 | 237812 | 611488 | 9 (0 refinements) | 0.90 | 5.16 | 12.22 | 48.5 |
    | lobes_cspline | 2 | 7108 → 22590 | 316254 | 813196 | 8 (0 refinements) | 0.86 | 12.82 | 33.72 | 104.5 |
    | lissajous_bspline | 2 | 4741 → 15103 | 211436 | 543664 | 9 (0 refinements) | 0.72 | 5.27 | 15.61 | 49.1 |
    | testpiece_section | 7 | 6565 → 23827 | 333612 | 857688 | 17 (0 refinements) | 1.04 | 27.62 | 59.79 | 473.3 |
    | testpiece_bspline | 7 | 20281 → 73538 | 1029566 | 2647284 | 21 (0 refinements) | 3.51 | 82.32 | 288.66 | 1739.5 |

Before the intervals next to rests were split (1cf4a62) the test piece's path jerk was 1.0077
(section 1.0075) at its knees, the time 14.6445 s (−0.008 %).  The reference stops when an LP
step gains less than 1e-4·T, so its times are upper bounds of the grid optimum to about that.
vcnc's jerk at joints is the knee rule (MD32310: the lead-in line → spline knee); "j joints out"
> 1.005 on the whole piece is vcnc's own excess, away from any joint.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path as FilePath

import numpy as np

from controller.io import atomic_write_text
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
        holds = float(result.metrics["dwell_time_s"])  # spindle start/stop, M functions, dwells: no motion
        motion = cycle - holds
        out.update(vcnc_cycle_time_s=cycle, vcnc_hold_time_s=holds, vcnc_time_s=motion, ratio=motion / ref.time_s,
                   vcnc_ratios=ratios, vcnc_wall_s=vcnc_wall,
                   vcnc_limit_violations=result.metrics.get("limit_violations"), knees=knees,
                   joints=int(jt.s_mm.size))
    return out


def quality_row(r: dict) -> str:
    c = r["reference_check"]
    ref = (f"{c['velocity']:.3f} {c['acceleration']:.3f} {c['jerk']:.4f} {c['path_jerk']:.4f} {c['feed']:.4f}"
           + ("" if r["reference_converged"] else " (not converged)"))
    if "vcnc_time_s" in r:
        v = r["vcnc_ratios"]
        vc = (f"| {r['vcnc_time_s']:.4f} (+ {r['vcnc_hold_time_s']:.1f}) | **{r['ratio']:.3f}** | {v['velocity']:.3f} {v['acceleration']:.3f} "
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
    parser.add_argument("--markdown", type=FilePath, help="write the two tables to this file")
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
    tables = markdown(results)
    print()
    print(tables)
    if args.markdown:
        header = f"machine: {machine_text()}; load average at the end: {os.getloadavg()[0]:.1f}\n\n"
        atomic_write_text(args.markdown, header + tables)
    if args.json:
        atomic_write_text(args.json, json.dumps(results, indent=1, default=float))


def markdown(results: list[dict]) -> str:
    """The two Markdown tables (quality, LP sizes and times) of ``results``."""
    lines = ["| path | mm | v, a only s | reference s | ref v a j pj feed (1 ms) | vcnc SOFT motion s (+ holds) | vcnc/ref | "
             "vcnc v a j (1 ms) | j joints out |",
             "| --- | ---: | ---: | ---: | --- | ---: | ---: | --- | ---: |",
             *(quality_row(r) for r in results),
             "",
             "| path | rests | LP nodes first → last | rows (last) | nonzeros (last) | jerk LP steps | "
             "first LP s | mean jerk LP s | max LP s | reference wall s |",
             "| --- | ---: | --- | ---: | ---: | --- | ---: | ---: | ---: | ---: |",
             *(lp_row(r) for r in results)]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
