"""Benchmark: the error measures on paths that retrace themselves, against paths that do not.

    python -m tests.benchmarks.bench_retrace [--only NAME ...] [--scale 0.1] [--profile]

Each retracing program is paired with one that does not retrace but has about as many blocks,
the same length and so about the same number of IPO cycles:

* ``back_and_forth``: ``G1 X10`` / ``G1 X0`` 10,000 times, against ``zigzag``: ``G1 X10 Y1`` /
  ``G1 X0 Y0.04`` ... (each pass 0.02 mm above the last: passes close together, none on another);
* ``circle_x1000``: a 40-segment circle (R 10 mm) driven 1,000 times, against ``helix_x1000``:
  the same circle rising 0.2 mm per turn;
* ``turn_2000``: ``G2 ... I-5 TURN=2000`` (R 5 mm, 2,000 full turns in one block), against
  ``helix_turn_2000``: the same arc rising 200 mm in Z (0.1 mm per turn).

Every program runs at F3000 on kx10 through :func:`controller.simulate.simulate`; the timer
reports the whole simulation (wall), the part of it spent in
:func:`controller.analysis.measure.measure_run` (the error measures, intercepted), the IPO cycles
and the ratio of each retracing program's measure time to its pair's (the target: at most 2).
``--scale`` shrinks the repeat counts (0.1: 1,000 lines, 100 circles, TURN=200) for a quick run.
Single runs: say the load (``uptime``) with the numbers.
"""

from __future__ import annotations

import argparse
import cProfile
import math
import os
import pstats
import tempfile
import time
from pathlib import Path as FilePath

from tests.benchmarks.common import machine, peak_rss_mb

FEED = "F3000"


def back_and_forth(n: int) -> str:
    return "\n".join(["G90 G64 G1 X0 Y0 Z0 " + FEED] + [f"X{10 if i % 2 == 0 else 0}" for i in range(n)] + ["M30"])


def zigzag(n: int) -> str:
    return "\n".join(["G90 G64 G1 X0 Y0 Z0 " + FEED]
                     + [f"X{10 if i % 2 == 0 else 0} Y{0.02 * (i + 1):.2f}" for i in range(n)] + ["M30"])


def circles(n: int, rise_mm: float = 0.0, segments: int = 40) -> str:
    lines = ["G90 G64 G1 X10 Y0 Z0 " + FEED]
    for turn in range(n):
        for k in range(1, segments + 1):
            a = 2 * math.pi * k / segments
            z = rise_mm * (turn + k / segments)
            lines.append(f"X{10 * math.cos(a):.4f} Y{10 * math.sin(a):.4f}" + (f" Z{z:.4f}" if rise_mm else ""))
    return "\n".join(lines + ["M30"])


def turns(n: int, rise_mm: float = 0.0) -> str:
    z = f" Z{rise_mm * n:.4f}" if rise_mm else ""
    return f"G90 G64 G1 X5 Y0 Z0 {FEED}\nG2 X5 Y0{z} I-5 J0 TURN={n}\nM30"


def cases(scale: float) -> list[tuple[str, str, str]]:
    """(name, program text, name of the non-retracing pair or '') in run order."""
    n_lines, n_circles, n_turns = (max(2, int(round(x * scale))) for x in (10_000, 1_000, 2_000))
    return [
        ("zigzag", zigzag(n_lines), ""),
        ("back_and_forth", back_and_forth(n_lines), "zigzag"),
        ("helix_x1000", circles(n_circles, 0.2), ""),
        ("circle_x1000", circles(n_circles), "helix_x1000"),
        ("helix_turn_2000", turns(n_turns, 0.1), ""),
        ("turn_2000", turns(n_turns), "helix_turn_2000"),
    ]


def run(name: str, text: str, folder: FilePath, profile: bool) -> dict:
    import controller.analysis.run_report as analysis
    from controller.simulate import simulate

    file = folder / f"{name}.mpf"
    file.write_text(text + "\n")
    spent = {"measures_s": 0.0}
    original = analysis.measure_run

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            spent["measures_s"] += time.perf_counter() - t0

    analysis.measure_run = timed  # the run report calls it by its module-level name
    prof = cProfile.Profile() if profile else None
    try:
        t0 = time.perf_counter()
        if prof:
            prof.enable()
        result = simulate(file, "kx10")
        if prof:
            prof.disable()
        wall = time.perf_counter() - t0
    finally:
        analysis.measure_run = original
    if prof:
        pstats.Stats(prof).sort_stats("cumulative").print_stats(25)
    m = result.metrics
    return {"name": name, "simulate_s": wall, "measures_s": spent["measures_s"],
            "ipo_cycles": int(round(m["cycle_time_s"] / result.machine.ipo_cycle_s)) if "cycle_time_s" in m else -1,
            "max_contour_mm": m.get("max_contour_error_mm"), "er_mm": m.get("analysis", {}).get("er", {}).get("max_mm")}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help="case names (each pair is run when one of it is)")
    ap.add_argument("--scale", type=float, default=1.0, help="repeat counts × this (default 1)")
    ap.add_argument("--profile", action="store_true", help="cProfile each simulation")
    args = ap.parse_args(argv)
    todo = cases(args.scale)
    if args.only:
        wanted = set(args.only) | {pair for name, _, pair in todo if name in args.only}
        todo = [c for c in todo if c[0] in wanted]
    print(f"{machine()}; load {os.getloadavg()[0]:.2f}; scale {args.scale}")
    rows = {}
    with tempfile.TemporaryDirectory(prefix="vcnc_retrace_") as tmp:
        for name, text, pair in todo:
            r = run(name, text, FilePath(tmp), args.profile)
            rows[name] = r
            ratio = ""
            if pair in rows and rows[pair]["measures_s"] > 0:
                ratio = (f"  measures ×{r['measures_s'] / rows[pair]['measures_s']:.2f}, "
                         f"simulate ×{r['simulate_s'] / rows[pair]['simulate_s']:.2f} of {pair}")
            print(f"{name:16s} {r['ipo_cycles']:>9d} cycles  simulate {r['simulate_s']:7.1f} s  "
                  f"measures {r['measures_s']:6.1f} s  max contour {r['max_contour_mm']:.3g} mm  "
                  f"Er {r['er_mm']:.3g} mm{ratio}", flush=True)
    print(f"peak RSS {peak_rss_mb():.0f} MB")


if __name__ == "__main__":
    main()
