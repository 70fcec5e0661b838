"""``vcnc testpiece``: write the test piece programs (G1, BSPLINE, CSPLINE) from one set of CAM points."""

from __future__ import annotations

import math
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from controller import __version__
from controller.cli.console import OutputError, out_console, writable_folder
from controller.errors import CncError, printable


class ModeChoice(str, Enum):
    """``--mode``: one interpolation, or all three programs."""

    linear = "linear"
    bspline = "bspline"
    cspline = "cspline"
    all = "all"


def register(app: typer.Typer) -> None:
    """Add the ``testpiece`` command to the main ``vcnc`` app."""
    app.command("testpiece")(testpiece)


def command_line(tolerance_mm: float, feed_mm_min: float, mode: str, out_dir: str) -> str:
    """The canonical command that makes these programs (written into their header)."""
    return f"vcnc testpiece --tolerance {tolerance_mm:g} --feed {feed_mm_min:g} --mode {mode} -o {out_dir}"


def testpiece(
    tolerance: Annotated[float, typer.Option("--tolerance", metavar="MM", help="CAM chordal tolerance, mm")] = 0.025,
    feed: Annotated[float, typer.Option("--feed", metavar="MM_MIN", help="finishing feed, mm/min")] = 4800.0,
    mode: Annotated[ModeChoice, typer.Option("--mode", metavar="linear|bspline|cspline|all",
                                             help="interpolation of the programs to write")]
    = ModeChoice.all,
    out: Annotated[Path, typer.Option("-o", "--out", metavar="DIR", help="output folder")] = Path("."),
) -> None:
    """Write the warped free-form test piece (finishing passes of a ball-end mill D6, tool tip) as
    testpiece_linear.mpf, testpiece_bspline.mpf and testpiece_cspline.mpf (same CAM points).

    The programs are deterministic: the same options give the same files, bit for bit."""
    # imported when the command runs, not with the app: `vcnc --help` starts without scipy
    from controller.nc.expr import MAX_NUMBER
    from controller.study.testpiece import MIN_TOLERANCE_MM, MODES, TestPieceSpec, write_programs

    if not MIN_TOLERANCE_MM <= tolerance < math.inf:
        raise CncError(f"--tolerance {tolerance:g} mm: must be a finite number of at least {MIN_TOLERANCE_MM:g} mm")
    if not 0 < feed < MAX_NUMBER:
        raise CncError(f"--feed {feed:g} mm/min: must be positive and below {MAX_NUMBER:.0e} (the NC value range)")
    if out.exists() and not out.is_dir():
        raise CncError(f"{out}: exists and is not a folder")
    writable_folder(out, "the programs")
    modes = MODES if mode is ModeChoice.all else (mode.value,)
    spec = TestPieceSpec(tolerance_mm=tolerance, feed_mm_min=feed)
    cmd = command_line(tolerance, feed, mode.value, str(out))
    try:
        written = write_programs(out, spec, modes, cmd, __version__)
    except OSError as exc:
        raise OutputError(f"{out}: cannot write the programs ({exc.strerror or exc})") from None
    for path in written:
        out_console.print(printable(f"wrote {path}"), markup=False)
