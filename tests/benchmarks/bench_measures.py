"""Benchmark: the exact error measures (``controller.analysis.measure_run``) on a long corpus run.

Two steps, so the ~25 s simulation runs once:

    python -m tests.benchmarks.bench_measures --prepare [PROGRAM]   # simulate, save the inputs
    python -m tests.benchmarks.bench_measures [--save OUT.npz] [--check REF.npz] [--profile]

``--prepare`` runs :func:`controller.simulate.simulate` on PROGRAM (default: the corpus'
``linuxcnc/stellabee1.ngc``) with ``measure_run`` intercepted, and stores what it receives — the
``RunArrays`` fields, the path ``Curve`` samples, the CAM points, lines and homes on the path, the
curvature tuple —
in ``/tmp/vcnc_bench_measures/inputs.npz``.  The timing step loads them, rebuilds the controller
path from the program for the curve's ``evaluate`` (~3 s, checked against the stored samples),
times ``measure_run`` alone (best of ``--repeats``; CPU = ``time.process_time``, which counts
every thread, and wall), prints the headline numbers, and optionally saves the per-sample result
arrays (``--save``) or compares them with a saved set (``--check``: largest difference of every
error array, must be <= 1e-9 mm).

``--baseline REV`` also times the distance engine and the error measures (``controller/nearest/``,
``analysis/error_profiles.py``, ``analysis/measure.py``) as they are at git revision REV, in the
same process on the same inputs and path, and compares the two results.

Run it pinned to one core as well (``taskset -c 0 python -m ...``): the target is single-core.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path as FilePath

import numpy as np

from tests.benchmarks.common import machine, peak_rss_mb

DIR = FilePath(os.environ.get("VCNC_BENCH_DIR", "/tmp/vcnc_bench_measures"))
CORPUS = FilePath(os.environ.get("VCNC_CORPUS", FilePath(__file__).resolve().parents[3] / "shared" / "corpus"))
DEFAULT_PROGRAM = CORPUS / "linuxcnc" / "stellabee1.ngc"
RUN_FIELDS = ("t_s", "s_mm", "pos_mm", "feed_mm_s", "line", "act_mm", "feed_prog_mm_s", "binding", "rapid",
              "path_acc_mm_s2")
TOL_MM = 1e-9


def prepare(program: FilePath) -> None:
    import controller.analysis.run_report as analysis
    from controller.simulate import simulate

    captured = {}
    original = analysis.measure_run

    def capture(run, **kwargs):
        captured["run"], captured["kwargs"] = run, kwargs
        return original(run, **kwargs)

    analysis.measure_run = capture  # the run report calls it by its module-level name
    try:
        t0 = time.perf_counter()
        result = simulate(program, "kx10")
        print(f"simulate {program.name}: {time.perf_counter() - t0:.1f} s wall")
    finally:
        analysis.measure_run = original
    run, kw = captured["run"], captured["kwargs"]
    path_curve, cam = kw["path"], kw["cam"]
    data = {f"run_{name}": getattr(run, name) for name in RUN_FIELDS if getattr(run, name) is not None}
    data["run_dwell_s"] = np.float64(run.dwell_s)
    data["run_names"] = np.array([f"{k}={v}" for k, v in run.names.items()])
    for prefix, curve in (("path", path_curve), ("cam", cam)):
        for name in ("s_mm", "pos_mm", "segment_line", "vertex_line"):
            data[f"{prefix}_{name}"] = getattr(curve, name)
    if kw.get("cam_s_mm") is not None:
        data["cam_home_s_mm"] = kw["cam_s_mm"]
    s_c, k_c, block_c, line_c, tan_c = kw["curvature"]
    data.update(curv_s=s_c, curv_k=k_c, curv_block=block_c, curv_line=line_c, curv_tan=tan_c)
    data["program"] = np.array(str(FilePath(program).resolve()))
    data["start_mm"] = np.asarray(result.machine.start_mm, dtype=float)
    DIR.mkdir(parents=True, exist_ok=True)
    np.savez(DIR / "inputs.npz", **data)
    print(f"saved {DIR}/inputs.npz ({run.t_s.size} IPO samples, {path_curve.s_mm.size} path samples, "
          f"{cam.s_mm.size} CAM points)")


def load():
    """(run, path Curve with evaluate, CAM Curve, curvature tuple, the CAM points' homes on the
    path (K,) mm or None) from ``--prepare``'s file."""
    from controller.analysis import Curve, RunArrays
    from controller.nc import read_program
    from controller.path import PathSettings, build_path
    from machine_models import load_machine

    z = np.load(DIR / "inputs.npz")
    names = dict(item.split("=", 1) for item in z["run_names"])
    run = RunArrays(**{name: z[f"run_{name}"] for name in RUN_FIELDS if f"run_{name}" in z},
                    names={int(k): v for k, v in names.items()}, dwell_s=float(z["run_dwell_s"]))
    prog = read_program(str(z["program"]), start_mm=tuple(z["start_mm"]))
    controller_path = build_path(prog.blocks, PathSettings.from_machine(load_machine("kx10")))

    def evaluate(s):
        return controller_path.evaluate(s, 0)[0]

    path = Curve(z["path_s_mm"], z["path_pos_mm"], z["path_segment_line"], z["path_vertex_line"], evaluate)
    drift = float(np.max(np.abs(evaluate(path.s_mm) - path.pos_mm)))
    if not drift <= TOL_MM:
        sys.exit(f"the rebuilt path is {drift:.3g} mm off the stored samples (the path code changed?): "
                 f"run --prepare again")
    cam = Curve(z["cam_s_mm"], z["cam_pos_mm"], z["cam_segment_line"], z["cam_vertex_line"])
    curvature = (z["curv_s"], z["curv_k"], z["curv_block"], z["curv_line"], z["curv_tan"])
    return run, path, cam, curvature, (z["cam_home_s_mm"] if "cam_home_s_mm" in z else None)


def baseline_measure_run(rev: str):
    """``measure_run`` with the distance engine (``controller/nearest/``) and the error measures
    (``controller/analysis/error_profiles.py``, ``measure.py``) as they are at git revision
    ``rev``, imported as the package ``_vcnc_baseline`` from a temporary copy (the other analysis
    modules are today's)."""
    import subprocess
    import tempfile

    root = FilePath(__file__).resolve().parents[2]

    def show(path: str) -> str:
        return subprocess.run(["git", "show", f"{rev}:{path}"], cwd=root, check=True, capture_output=True,
                              text=True).stdout

    listing = subprocess.run(["git", "ls-tree", "--name-only", f"{rev}", "controller/nearest/"], cwd=root,
                             check=True, capture_output=True, text=True).stdout.split()
    files = [p for p in listing if p.endswith(".py")] + ["controller/analysis/error_profiles.py",
                                                         "controller/analysis/measure.py"]
    tmp = FilePath(tempfile.mkdtemp(prefix="vcnc_baseline_"))
    for package in ("_vcnc_baseline", "_vcnc_baseline/nearest", "_vcnc_baseline/analysis"):
        (tmp / package).mkdir(parents=True, exist_ok=True)
        (tmp / package / "__init__.py").touch()
    for path in files:
        source = show(path)
        for name in ("controller.nearest", "controller.analysis.error_profiles", "controller.analysis.measure"):
            source = source.replace(name, name.replace("controller.", "_vcnc_baseline.", 1))
        (tmp / path.replace("controller/", "_vcnc_baseline/", 1)).write_text(source)
    sys.path.insert(0, str(tmp))
    from _vcnc_baseline.analysis.measure import measure_run

    return measure_run


def result_arrays(m) -> dict[str, np.ndarray]:
    out = {}
    for key, profile in (("er", m.interpolation), ("contour", m.contour), ("total", m.total)):
        for name in ("s_mm", "error_mm", "line", "ref_s_mm"):
            out[f"{key}_{name}"] = getattr(profile, name)
    return out


def timed(fn, repeats: int):
    """(best CPU s, best wall s, last result)."""
    cpu = wall = float("inf")
    result = None
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        result = fn()
        cpu, wall = min(cpu, time.process_time() - c0), min(wall, time.perf_counter() - w0)
    return cpu, wall, result


def report(label: str, cpu: float, wall: float, m, repeats: int) -> None:
    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"| {label}, best of {repeats} | {cpu:.2f} s CPU | {wall:.2f} s wall | {affinity} core(s) "
          f"| load {os.getloadavg()[0]:.2f} | {machine()} |")
    for key, profile in (("Er", m.interpolation), ("contour", m.contour), ("total", m.total)):
        st = profile.stats()
        print(f"    {key}: max {st.max_mm * 1e3:.9f} µm, RMS {st.rms_mm * 1e3:.9f} µm, p95 {st.p95_mm * 1e3:.9f} µm")


def compare(arrays: dict[str, np.ndarray], ref) -> bool:
    """Print the largest difference of every result array; True if the errors agree to TOL_MM."""
    worst = 0.0
    for name, value in arrays.items():
        if ref[name].shape != value.shape:
            print(f"    {name}: shape {value.shape} != reference {ref[name].shape}")
            return False
        if name.endswith("_line"):
            print(f"    {name}: {int(np.count_nonzero(value != ref[name]))} differing NC lines")
            continue
        diff = float(np.max(np.abs(value - ref[name]), initial=0.0))
        print(f"    {name}: max |diff| {diff:.3g} mm")
        if name.endswith("error_mm"):
            worst = max(worst, diff)
    ok = worst <= TOL_MM
    print(f"    largest error difference {worst:.3g} mm: {'OK' if ok else 'FAIL'} (tolerance {TOL_MM} mm)")
    return ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--prepare", nargs="?", const=str(DEFAULT_PROGRAM), metavar="PROGRAM",
                    help="simulate PROGRAM (default: stellabee1) and save measure_run's inputs")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline", metavar="REV", help="also time the engine and measures of git revision REV")
    ap.add_argument("--save", metavar="OUT.npz", help="save the result arrays")
    ap.add_argument("--check", metavar="REF.npz", help="compare the result arrays with a saved set")
    ap.add_argument("--profile", action="store_true", help="cProfile one call (top 30 by internal time)")
    args = ap.parse_args()
    if args.prepare:
        prepare(FilePath(args.prepare))
        return
    from controller.analysis.measure import measure_run

    run, path, cam, curvature, cam_s = load()
    print(f"measure_run inputs: {run.t_s.size} IPO samples, {path.s_mm.size} path samples, "
          f"{cam.s_mm.size} CAM points")
    ok = True
    base = None
    if args.baseline:
        base_run = baseline_measure_run(args.baseline)
        cpu, wall, base = timed(lambda: base_run(run, path=path, cam=cam, curvature=curvature), args.repeats)
        report(f"measure_run at {args.baseline}", cpu, wall, base, args.repeats)
    call = lambda: measure_run(run, path=path, cam=cam, curvature=curvature, cam_s_mm=cam_s)  # noqa: E731
    if args.profile:
        import cProfile
        import pstats

        prof = cProfile.Profile()
        prof.runcall(call)
        pstats.Stats(prof).sort_stats("tottime").print_stats(30)
    cpu, wall, m = timed(call, args.repeats)
    report("measure_run (working tree)", cpu, wall, m, args.repeats)
    print(f"    peak RSS {peak_rss_mb():.0f} MB")
    arrays = result_arrays(m)
    if base is not None:
        print(f"  against {args.baseline}:")
        ok &= compare(arrays, result_arrays(base))
    if args.save:
        np.savez(args.save, **arrays)
        print(f"saved the result arrays to {args.save}")
    if args.check:
        print(f"  against {args.check}:")
        ok &= compare(arrays, np.load(args.check))
    if not ok:
        sys.exit(1)


if __name__ == "__main__":
    main()
