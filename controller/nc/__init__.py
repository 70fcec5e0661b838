"""NC reader stage: NC program text -> fully resolved :class:`~controller.nc.blocks.Block` objects.

Input: an NC program, a file path or text (Sinumerik, Fanuc/ISO or LinuxCNC
dialect; detected from the content and extension, or forced).
Output: an :class:`NcProgram` whose ``blocks`` are :class:`Block` tuples in
execution order, in absolute machine coordinates in mm (program coordinates
plus the work offset of the :class:`MachineFrame`, zero by default) with the feed
in mm/s (whatever the program wrote: inches, incremental, frames, variables,
expressions, loops), each with its :class:`Modal` state and source location;
plus the warnings.  Errors a user can fix raise
:class:`~controller.errors.NcProgramErrors` (file:line:col, up to 20 at once).

    program = read_program("part.mpf")          # dialect detected, or dialect="sinumerik"
    for block in program.blocks: ...             # absolute mm, feed in mm/s, modal state

Must not import any other stage (path, planner, ipo, drives, analysis,
compensation, study, cli, simulate, machine_models): only ``controller.errors``,
``controller.units``, ``controller.perf`` (a helper, not a stage) and numpy.

Modules, in the order a line goes through them:

``source``        text -> lines, with random access for jumps
``words``         one line -> words (scanner); call argument splitting
``expr``          expressions in words (``R1*2``, ``[#1+1]``)
``gcodes``        G/M code and keyword tables per dialect
``fast_path``     plain G0/G1 lines and ISO arcs straight to their block
``sorting``       step 2: words -> G groups, addresses, M codes, keywords, calls, assignments
``resolve``       step 3: a handler per G group and keyword -> the line's next modal values
``coordinates``   programmed coordinates -> absolute mm (the one end-point formula)
``motion_blocks`` step 4: line, arc, spline, dwell, stop and canned-cycle blocks
``canned``        ISO drilling cycles -> moves
``execute``       step 4: block, commit, M codes, control flow
``flow``          jumps, conditions, loops, declarations, subprograms
``state``         the modal record between lines and its commit; warnings
``block_error``   the block error and the program end every step may raise
``interpreter``   the driver: runs the steps per line, collects errors
``program``       the API: ``read_program``, ``iter_blocks``, dialect detection
``blocks``        the output types
"""

from controller.nc.blocks import (
    ArcData, Block, Compressor, Dynamics, Modal, Motion, PathMode, Plane, SplineBoundary, SplineData,
    SplineKind, Units,
)
from controller.nc.coordinates import MachineFrame
from controller.nc.gcodes import Dialect
from controller.nc.program import NcProgram, detect_dialect, iter_blocks, read_program
from controller.nc.state import NcWarning

__all__ = [
    "ArcData", "Block", "Compressor", "Dialect", "Dynamics", "MachineFrame", "Modal", "Motion", "NcProgram", "NcWarning",
    "PathMode", "Plane", "SplineBoundary", "SplineData", "SplineKind", "Units", "detect_dialect",
    "iter_blocks", "read_program",
]
