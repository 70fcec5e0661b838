"""Benchmark: the whole `vcnc simulate` on long corpus programs (wall time, real-time factor, memory).

    python -m tests.benchmarks.bench_simulate [--ipo 0.001] [program ...]
"""

from __future__ import annotations

import argparse
import time

from controller.simulate import simulate
from tests.benchmarks.common import machine, peak_rss_mb
from tests.conftest import CORPUS

CASES = ["generic/camotics_tiger.nc", "linuxcnc/stellabee1.ngc"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ipo", type=float, default=0.001)
    ap.add_argument("programs", nargs="*")
    args = ap.parse_args()
    for name in args.programs or CASES:
        stages: list[tuple[str, float]] = []
        c0, w0 = time.process_time(), time.perf_counter()
        result = simulate(CORPUS / name if not name.startswith("/") else name, "kx10",
                          overrides=[f"controller.ipo_cycle_s={args.ipo}"],
                          progress=lambda st: stages.append((st, time.perf_counter())))
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        cycle = result.metrics["cycle_time_s"]
        split = ", ".join(f"{a} {b - t:.1f}" for (a, t), (_, b) in zip(stages, stages[1:] + [("end", w0 + wall)]))
        print(f"| simulate `{name}` at {args.ipo * 1000:g} ms IPO | {result.metrics['ipo_cycles']} cycles | "
              f"cycle time {cycle:.0f} s | {wall:.1f} s wall, {cpu:.1f} s CPU | {cycle / wall:.0f}x real time | "
              f"{peak_rss_mb():.0f} MB peak | {machine()} |")
        print(f"|   stages (s wall): {split} |")


if __name__ == "__main__":
    main()
