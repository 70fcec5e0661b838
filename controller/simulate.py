"""One run of a program on a machine: it only wires the stages.

    program  = read_program(file)                          controller/nc/        text -> blocks
    path     = build_path(blocks, settings)                controller/path/      blocks -> r(s)
    travel   = check_travel(path, software limits)         controller/path/      within the travel?
    samples  = path_samples(path, machine)                 controller/planner/   r(s) -> planner grid
    plan     = plan_feed(samples, limits, profile)         controller/planner/   -> s(t), v(t), a(t)
    cycles   = run_cycles(SetpointStream(plan, r(s)),      controller/ipo/       every IPO cycle, chunk by chunk:
                          DriveStream(drives),             controller/drives/    set-points -> drives ->
                          LimitChecker(limits))            controller/ipo/       limit checks -> running measures
    report   = RunReport.from_run(..., cycles)             controller/analysis/  the measures (metrics.json)

The run starts at rest at the start position (the machine model's ``start_mm``, the origin
by default, or ``start_mm=``) and ends at rest at the last point.  The program is read in
machine coordinates (the machine's work offsets and reference positions, ``setup``).  Dwells
(G4) and the machine cycle's events (tool change, spindle, stops, coolant, program start and
end: the machine's ``[cycle]`` times) hold the set-point for their time.  A path that leaves
the machine's travel (``axes.<a>.min_mm/max_mm``, machine coordinates) is an error naming its
NC line, or with ``allow_travel`` a limit violation ("position") in the report.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property, partial
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

from controller import __version__
from controller.analysis.run_report import CamPolyline, RunReport
from controller.drives.servo import AxisResponse, DriveStream
from controller.errors import CncError
from controller.ipo.limits import LimitChecker, LimitViolation
from controller.ipo.loop import ChunkHook, run_cycles
from controller.ipo.setpoints import SetpointStream, Trajectory, dwells, path_position
from controller.nc import MachineFrame, NcProgram, read_program
from controller.path import Path, PathSettings, build_path
from controller.path.travel import TravelWatch, check_travel
from controller.perf import tune_allocator
from controller.planner import (
    DEFAULT_STEP_MM, FeedPlan, PathSamples, PlannerLimits, path_samples, plan_feed, profile_for,
)
from machine_models import MachineModel, load_machine

if TYPE_CHECKING:  # toppra is imported only when a reference is asked for
    from controller.planner.reference import ReferenceResult

Progress = Callable[[str], None]
#: Fewest IPO cycles a run can be measured on: the measures take third differences of the
#: set-points (jerk), which need 4 (:class:`controller.analysis.measure.RunArrays`).
MIN_RUN_CYCLES = 4


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Everything one run produced; ``report`` holds its measures and ``metrics`` (the report's
    ``to_dict()``) is the JSON-able summary (``metrics.json``).

    ``trajectory`` and ``response`` hold every IPO cycle when ``stride`` is 1, else every
    ``stride``-th one (long runs, :data:`controller.ipo.loop.KEEP_ROWS`); the measures over
    every cycle are in ``report`` (:class:`~controller.analysis.run_report.RunReport`).
    """

    program: NcProgram
    machine: MachineModel
    path: Path
    samples: PathSamples
    plan: FeedPlan
    trajectory: Trajectory
    response: AxisResponse
    report: RunReport
    reference: ReferenceResult | None = None
    stride: int = 1

    @property
    def violations(self) -> tuple[LimitViolation, ...]:
        return self.report.violations

    @cached_property
    def metrics(self) -> dict[str, Any]:
        """``report.to_dict()`` (made once)."""
        return self.report.to_dict()

    def to_dict(self) -> dict[str, Any]:
        """Metrics plus the run's identity (program, machine, vcnc version)."""
        return {"program": self.program.file, "machine": self.machine.name, "vcnc_version": __version__,
                **self.metrics}

    def plot(self, kind: str = "feed"):
        """A matplotlib Figure: ``"feed"`` (feed along the path, coloured by binding limit) or
        ``"contour"`` (the path coloured by contour error)."""
        from controller.analysis import run_figures  # matplotlib: imported only for figures

        return run_figures.figure(self, kind)


def _as_program(program: str | FilePath | NcProgram, dialect: str | None, start_mm, frame, loop_limit: int | None,
                progress: Callable[[int, int, int], None] | None) -> NcProgram:
    if isinstance(program, NcProgram):
        return program
    extra = {} if loop_limit is None else {"loop_limit": loop_limit}
    return read_program(program, dialect=dialect, start_mm=start_mm, frame=frame, progress=progress, **extra)


def _hooks(*hooks: ChunkHook | None) -> ChunkHook | None:
    """One ``on_chunk`` hook that calls each given one in turn (None if there is none)."""
    given = [h for h in hooks if h is not None]
    if len(given) <= 1:
        return given[0] if given else None

    def each(rows, actual_mm) -> None:
        for hook in given:
            hook(rows, actual_mm)

    return each


def _travel_violations(watch: TravelWatch) -> tuple[LimitViolation, ...]:
    """The excesses over the software limits as limit violations ("position": coordinate and limit, mm)."""
    return tuple(LimitViolation(ex.axis, "position", ex.value_mm, ex.limit_mm, cycles, t_s, ex.loc.line)
                 for ex, cycles, t_s in watch.results())


def _as_machine(machine: str | FilePath | MachineModel, overrides: Sequence[str]) -> MachineModel:
    if isinstance(machine, MachineModel):
        return machine.with_overrides(overrides) if overrides else machine
    return load_machine(machine, overrides)


def simulate(
    program: str | FilePath | NcProgram,
    machine: str | FilePath | MachineModel = "kx10",
    *,
    overrides: Sequence[str] = (),
    dialect: str | None = None,
    start_mm: tuple[float, float, float] | None = None,
    reference: bool = False,
    step_mm: float = DEFAULT_STEP_MM,
    progress: Progress | None = None,
    cam: CamPolyline | None = None,
    on_chunk: ChunkHook | None = None,
    allow_travel: bool = False,
    loop_limit: int | None = None,
    read_progress: Callable[[int, int, int], None] | None = None,
    cycle_progress: Callable[[int, int], None] | None = None,
) -> SimulationResult:
    """Run a program through the virtual controller and the drives.

    Parameters
    ----------
    program : path or NcProgram
        The NC program (its dialect detected unless ``dialect`` is given).
    machine : name, path or MachineModel
        ``"kx10"`` by default; ``overrides`` like ``"controller.lookahead_blocks=10"``.
    start_mm : (x, y, z), optional
        Start position, mm (default: the machine model's ``start_mm``).
    reference : bool
        Also compute the toppra time-optimal bound (``metrics["reference_time_s"]``).
    step_mm : float
        Nominal planner grid step, mm.
    progress : callable, optional
        Called with the name of each stage as it starts.
    cam : (points (K, 3) mm, lines (K,)), optional
        The CAM reference polyline for Er and the total error (default: the program's own
        programmed points, :func:`controller.analysis.run_report.cam_points`).
    on_chunk : callable, optional
        Called with every chunk of set-points (a Trajectory) and their actual positions
        ((n, 3) mm), in order: every IPO cycle, e.g. for a trace file.
    allow_travel : bool
        A path outside the software limits is simulated and reported as "position" limit
        violations (set-points beyond, the worst one) instead of refused.
    loop_limit : int, optional
        Lines the program may execute again in loops (default
        :data:`controller.nc.interpreter.LOOP_LIMIT`).
    read_progress : callable, optional
        ``read_progress(lines, bytes_read, bytes_total)`` while the program is read.
    cycle_progress : callable, optional
        ``cycle_progress(cycles_done, cycles_total)`` after every chunk of the cycle loop (the
        total is the set-point stream's IPO cycles, known before the loop starts).

    Raises
    ------
    CncError
        Anything the user can fix (program, machine file, overrides, an unplannable program).

    Notes
    -----
    The first call raises glibc's allocator thresholds for the whole process
    (:func:`controller.perf.tune_allocator`; ``VCNC_ALLOCATOR=default`` opts out).
    """
    say = progress or (lambda stage: None)
    tune_allocator()
    mach = _as_machine(machine, overrides)
    say("reading the program")
    prog = _as_program(program, dialect, tuple(start_mm) if start_mm is not None else tuple(mach.start_mm),
                       MachineFrame.from_setup(mach.setup), loop_limit, read_progress)
    say("building the path")
    path = build_path(prog.blocks, PathSettings.from_machine(mach))
    if not path.length_mm > 0:
        raise CncError(f"{prog.file}: the program has no motion to simulate")
    travel = check_travel(path, [(a.min_mm, a.max_mm) for a in mach.axes], allow=allow_travel, machine=mach.name)
    watch = TravelWatch(travel) if travel else None
    samples = path_samples(path, mach, step_mm)
    limits, profile = PlannerLimits.from_machine(mach), profile_for(prog.blocks)
    say("planning the feed")
    plan = plan_feed(samples, limits, profile)
    say("interpolating, drives, limit checks")
    cycle_s = mach.controller.ipo_cycle_s
    stream = SetpointStream(plan, path_position(path), cycle_s, dwells(path.events, cycle_s))
    drives = DriveStream.for_blocks(mach.drives, cycle_s, [b.modal.feedforward for b in prog.blocks],
                                    partial(path.block_at, sorted_input=True))
    checker = LimitChecker.for_plan(limits, samples, profile)
    counter = None
    if cycle_progress is not None:
        done = [0]

        def counter(rows, actual_mm) -> None:
            done[0] += rows.t_s.size
            cycle_progress(done[0], stream.n_rows)

    cycles = run_cycles(stream, drives, checker, samples.feed_at_sorted, _hooks(on_chunk, watch, counter))
    if cycles.n_rows < MIN_RUN_CYCLES:
        raise CncError(f"{prog.file}: the program moves {path.length_mm:.3g} mm in {cycles.n_rows} IPO cycles: "
                       f"too short to measure (at least {MIN_RUN_CYCLES} cycles)")
    ref = None
    if reference:
        say("time-optimal reference (toppra)")
        from controller.planner.reference import reference_time  # toppra: imported only when asked for

        ref = reference_time(samples, limits)
    say("error measures")
    report = RunReport.from_run(prog, path, samples, plan, cycles, stream.dwell_total_s,
                                None if ref is None else ref.reference_time_s, cam,
                                None if ref is None else ref.failure)
    if watch is not None:  # travel excesses join the dynamic violations (a cycle over both counts twice)
        travel = _travel_violations(watch)
        limits_found = replace(report.limits, violations=travel + report.limits.violations,
                               violation_cycles=report.limits.violation_cycles + sum(v.cycles for v in travel))
        report = replace(report, limits=limits_found)
    return SimulationResult(prog, mach, path, samples, plan, cycles.trajectory, cycles.response, report, ref,
                            cycles.stride)
