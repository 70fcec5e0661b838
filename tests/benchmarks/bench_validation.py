"""Benchmark: vcnc against the NIST Hurco runs, and leave one program out.

    python -m tests.benchmarks.bench_validation [-m hurco_vmx24] [--fit KEY[,KEY…]] [--no-replay]
                                                [--max-evaluations N]

1. ``validate`` of every program with its logs (OP2 runs 10–12, OP3 runs 06–08, OP4 run 01) on the
   machine: measured median, predicted, error, share of the measured time in blocks within 10 %.
2. **Leave one program out**: for each program, calibrate ``--fit`` on the *other* programs, then
   validate the held-out program with the fitted model and print its error.  The model is never
   fitted on the program it predicts, so the errors say how well the machine keys carry over to a
   program not seen (rerun with the machine-cycle event keys once they are modelled).

A program whose log does not belong to it is reported as refused (the reason printed) and left
out of both parts.  One Markdown table row per result.
"""

from __future__ import annotations

import argparse
import time

from controller.errors import CncError
from controller.validation.calibrate import MAX_EVALUATIONS, calibrate, load_case
from controller.validation.compare import validate
from machine_models import load_machine
from tests.benchmarks.common import machine as host
from tests.validation.synthetic import NIST

PROGRAMS = [
    ("OP2", "box_op2_front.NC", ["box_op2_front.run10.shdr.txt", "box_op2_front.run11.shdr.txt",
                                 "box_op2_front.run12.shdr.txt"]),
    ("OP3", "box_op3_back.NC", ["box_op3_back.run06.shdr.txt", "box_op3_back.run07.shdr.txt",
                                "box_op3_back.run08.shdr.txt"]),
    ("OP4", "box_op4_left_engraving.NC", ["box_op4_left_engraving.run01.shdr.txt"]),
]
DEFAULT_FIT = "axes.*.max_accel_mm_s2,axes.*.max_jerk_mm_s3"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("-m", "--machine", default="hurco_vmx24")
    ap.add_argument("--fit", default=DEFAULT_FIT)
    ap.add_argument("--no-replay", action="store_true")
    ap.add_argument("--max-evaluations", type=int, default=MAX_EVALUATIONS)
    args = ap.parse_args()
    replay = not args.no_replay
    base = load_machine(args.machine)
    print(f"machine {args.machine}, overrides {'replayed' if replay else 'not replayed'}, {host()}")
    print("| program | measured (s) | predicted (s) | error | blocks within 10 % |")
    print("| --- | --- | --- | --- | --- |")
    usable = []
    for name, prog, logs in PROGRAMS:
        paths = [NIST / p for p in logs]
        try:
            v = validate(NIST / prog, paths, base, replay=replay)
        except CncError as exc:
            print(f"| {name} | refused: {exc} | | | |")
            continue
        usable.append((name, prog, paths))
        print(f"| {name} | {v.measured_cycle_time_s:.2f} | {v.predicted_cycle_time_s:.2f} | "
              f"{v.cycle_time_error_pct:+.2f} % | {v.share_within_10pct:.1%} |")
    if len(usable) < 2:
        print("leave one program out: needs at least two usable programs")
        return
    print(f"\nleave one program out, fit {args.fit}")
    print("| predicted | fitted on | fitted values | error before | error after | blocks within 10 % after | "
          "wall |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, prog, paths in usable:
        others = [(n, p, ls) for n, p, ls in usable if n != name]
        t0 = time.perf_counter()
        cases = [load_case(NIST / p, ls, base, replay=replay) for _, p, ls in others]
        cal = calibrate(cases, base, [args.fit], max_evaluations=args.max_evaluations)
        before = validate(NIST / prog, paths, base, replay=replay)
        after = validate(NIST / prog, paths, cal.fitted, replay=replay)
        values = ", ".join(f"{r['key']} = {r['fitted']:.4g} ± {r['sigma']:.2g}" for r in cal.rows())
        print(f"| {name} | {', '.join(n for n, _, _ in others)} | {values} | {before.cycle_time_error_pct:+.2f} % | "
              f"{after.cycle_time_error_pct:+.2f} % | {after.share_within_10pct:.1%} | "
              f"{time.perf_counter() - t0:.0f} s |")


if __name__ == "__main__":
    main()
