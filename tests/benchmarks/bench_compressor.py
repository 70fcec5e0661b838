"""Compressor and G642 on dense CAM polylines (issue 15): cycle time, deviation, limit use.

Run on demand: ``python tests/benchmarks/bench_compressor.py [--only NAME ...] [--reference]``.

Cases: the 2000 points of ``lobes_cspline`` (tests/support/optimality_paths.py, 352 mm) as G1
blocks of 0.176 mm, and the linear test pieces (``programs/testpiece_linear.mpf``,
``programs/testpiece_paper_linear.mpf``), each run as written (G64) and with a head line
``G642 CTOL=0.01`` or ``COMPCAD G642 CTOL=0.01`` (so the compressor and the corner rounding
use the same 10 µm), on kx10 with the optimality benchmark's overrides (a = 3 m/s², j = 50 m/s³,
IPO 1 ms).  Per run: cycle time (``metrics.json``), the path's deviation from the programmed
points (CAM → path, exact: :func:`controller.path.interpolation_error`), and the largest per-axis
ratio to v, a, j in the 1 ms set-points (``bench_optimality.setpoint_ratios``).
``--reference``: also the jerk-limited reference time of the CSPLINE through the lobes points.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path as FilePath

import numpy as np

from controller.nc import read_program
from controller.path import PathSettings, build_path, interpolation_error
from controller.simulate import simulate
from machine_models import load_machine
from tests.benchmarks.bench_optimality import OVERRIDES, joint_cycles, setpoint_ratios
from tests.benchmarks.common import machine as machine_text
from tests.benchmarks.jerk_reference import ReferenceLimits, ReferencePath, reference
from tests.support.optimality_paths import lobes_cspline

ROOT = FilePath(__file__).resolve().parents[2]
HEADS = {"G64": None, "G642": "G642 CTOL=0.01", "COMPCAD G642": "COMPCAD G642 CTOL=0.01"}


def lobes_g1() -> str:
    """The lobes points as G1 blocks (the CSPLINE word replaced by G1)."""
    return lobes_cspline().replace("CSPLINE BAUTO EAUTO", "G1")


def with_head(text: str, head: str | None) -> str:
    """``head`` inserted before the first motion line (after the G17/G90 and SOFT lines)."""
    if head is None:
        return text
    lines = text.splitlines()
    at = next(i for i, ln in enumerate(lines) if "SOFT" in ln) + 1
    return "\n".join(lines[:at] + [head] + lines[at:]) + "\n"


def run(name: str, program: FilePath) -> dict:
    mach = load_machine("kx10", OVERRIDES)
    path = build_path(read_program(program).blocks, PathSettings.from_machine(mach))
    er = interpolation_error(path)
    result = simulate(program, mach)
    traj = result.trajectory
    limits = ReferenceLimits.from_machine(mach)
    jt = path.joint_table
    ratios = setpoint_ratios(traj.pos_mm, traj.cycle_s, limits, joint_cycles(traj.s_mm, np.asarray(jt.s_mm)))
    kinds = np.bincount(path.element_table.kind_code, minlength=10)
    return {"name": name, "time_s": float(result.metrics["cycle_time_s"]), "cam_to_path_mm": er.cam_to_path_max_mm,
            "er_mm": er.max_mm, "ratios": ratios, "elements": int(path.geometry.n_elements),
            "compressed": int(kinds[9]), "blends": int(kinds[8]), "stride": result.stride,
            "violations": result.metrics.get("limit_violations")}


def row(r: dict) -> str:
    v = r["ratios"]
    return (f"| {r['name']} | {r['time_s']:.3f} | {1000 * r['cam_to_path_mm']:.2f} | {1000 * r['er_mm']:.2f} | "
            f"{v['velocity']:.3f} {v['acceleration']:.3f} {v['jerk']:.3f} | {v['jerk_without_joints']:.3f} | "
            f"{r['elements']} ({r['compressed']} compressed, {r['blends']} blends) | {r['violations']} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    bases = ["lobes_g1", "testpiece_linear", "testpiece_paper_linear"]
    parser.add_argument("--only", nargs="+", choices=bases, help="programs to run (default: all)")
    parser.add_argument("--reference", action="store_true", help="also the jerk-limited reference of the lobes")
    args = parser.parse_args()
    print(f"machine: {machine_text()}; kx10 with {' '.join(OVERRIDES)}")
    print("| program | cycle s | CAM → path µm | Er µm | v a j (1 ms) | j joints out | elements | violations |")
    print("| --- | ---: | ---: | ---: | --- | ---: | --- | --- |")
    with tempfile.TemporaryDirectory() as tmp:
        for base in args.only or bases:
            text = lobes_g1() if base == "lobes_g1" else (ROOT / "programs" / f"{base}.mpf").read_text()
            for label, head in HEADS.items():
                f = FilePath(tmp) / f"{base}_{label.replace(' ', '_')}.mpf"
                f.write_text(with_head(text, head))
                print(row(run(f"{base} {label}", f)), flush=True)
        if args.reference:
            f = FilePath(tmp) / "lobes_cspline.mpf"
            f.write_text(lobes_cspline())
            mach = load_machine("kx10", OVERRIDES)
            path = build_path(read_program(f).blocks, PathSettings.from_machine(mach))
            ref = reference(ReferencePath.from_path(path, ReferenceLimits.from_machine(mach)), mach, 0.05)
            print(f"jerk-limited reference of the CSPLINE through the lobes points: {ref.time_s:.3f} s")


if __name__ == "__main__":
    main()
