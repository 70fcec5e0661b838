"""Hand-made and synthetic SHDR logs for the validation tests.

``shdr_text`` writes observations as the Hurco adapter does (``timestamp|item|value``, 7 decimals,
``Z``); ``simulated_log`` makes the log of a run from vcnc's own simulation, every line observed
at the instant the simulation enters it, so measured and predicted times agree by construction.
"""

from __future__ import annotations

import datetime as dt
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pytest

from controller.nc import read_program
from controller.simulate import simulate
from controller.validation.lines import LineTimer, file_lines
from machine_models import MachineModel

def _find_nist() -> Path:
    """``../shared/validation/nist`` next to the checkout or a folder above it (``VCNC_NIST`` if set)."""
    if os.environ.get("VCNC_NIST"):
        return Path(os.environ["VCNC_NIST"])
    repo = Path(__file__).resolve().parents[2]
    for folder in repo.parents:
        if (folder / "shared" / "validation" / "nist").is_dir():
            return folder / "shared" / "validation" / "nist"
    return repo.parent / "shared" / "validation" / "nist"


#: The NIST programs and logs (tests that need them are skipped without).
NIST = _find_nist()
needs_nist = pytest.mark.skipif(not NIST.is_dir(), reason=f"NIST logs not found at {NIST} (set VCNC_NIST)")

BASE = dt.datetime(2017, 2, 8, 10, 0, 0, tzinfo=dt.timezone.utc)
BASE_EPOCH_S = BASE.timestamp()


def stamp(t_s: float) -> str:
    """``t_s`` seconds after :data:`BASE` as an SHDR timestamp (0.1 µs)."""
    whole = int(np.floor(t_s))
    frac = t_s - whole
    text = (BASE + dt.timedelta(seconds=whole)).strftime("%Y-%m-%dT%H:%M:%S")
    return f"{text}.{int(round(frac * 1e7)):07d}Z" if round(frac * 1e7) < 1e7 else stamp(whole + 1.0)


def shdr_text(events: Iterable[tuple[float, str, object]]) -> str:
    """``(t_s, item, value)`` observations -> SHDR text (in the order given)."""
    return "".join(f"{stamp(t)}|{item}|{value}\n" for t, item, value in events)


def run_events(line_starts: Sequence[tuple[float, int]], end_s: float, start_s: float = 0.0,
               extra: Iterable[tuple[float, str, object]] = ()) -> list[tuple[float, str, object]]:
    """ACTIVE at ``start_s``, ``Block_Number`` at each (t, line), PROGRAM_COMPLETED at ``end_s``;
    ``extra`` observations merged in time order."""
    events = [(start_s, "Program_Status", "ACTIVE")]
    events += [(t, "Block_Number", line) for t, line in line_starts]
    events += list(extra)
    events.append((end_s, "Program_Status", "PROGRAM_COMPLETED"))
    return sorted(events, key=lambda e: e[0])


def line_seconds(program_path, machine: MachineModel) -> tuple[np.ndarray, float]:
    """vcnc's seconds per line (n_lines + 1,) and cycle time for the program on the machine."""
    timer = LineTimer()
    program = read_program(program_path, start_mm=tuple(machine.start_mm))
    result = simulate(program, machine, on_chunk=timer)
    return timer.seconds(result.plan, len(file_lines(program_path))), float(result.metrics["cycle_time_s"])


def simulated_log(program_path, machine: MachineModel, start_s: float = 5.0) -> tuple[str, float]:
    """The SHDR text of a run exactly as vcnc predicts it, and vcnc's cycle time (s): every line
    with time > 0 is observed at the instant the simulation reaches it, and the run ends when the
    last line's time is up (the line times add up to the cycle time less its rounding up to a
    whole IPO cycle)."""
    per_line, cycle = line_seconds(program_path, machine)
    t, starts = start_s, []
    for line, seconds in enumerate(per_line):
        if seconds > 0 and line > 0:
            starts.append((t, line))
        t += seconds
    return shdr_text(run_events(starts, start_s + float(per_line.sum()), start_s)), cycle
