"""Smooth curvy test programs for the optimality benchmark (issue 13, acceptance "Optimality").

Each function returns the text of a deterministic Sinumerik program that starts at the program
zero (the machine's default start position), so the spline begins where the tool stands and
the path is one smooth curve from rest to rest, with no lead-in line and no knee:

* :func:`lobes_cspline`: 2000 CSPLINE points on a closed lobed curve, two superposed lobe
  frequencies (7 and 41 per turn) on a 50 mm circle, with a gentle Z wave; 352 mm long,
  radii of curvature down to about 3.8 mm (the DOMAIN.md §5 class of path: 2000 segments,
  ~353 mm).
* :func:`sine_cspline`: 1000 CSPLINE points of y = 5·sin(2πx/25) mm, x step 0.2 mm; 264 mm,
  smallest radius λ²/(4π²A) = 3.17 mm at the crests.
* :func:`lissajous_bspline`: 800 BSPLINE control points of a 3-D figure eight
  (35·sin θ, 20·sin 2θ + 0.6·sin 13θ, 3·sin 3θ) mm; 234 mm, radii down to about 3.4 mm.

The feed is F4800 (80 mm/s, the paper's finishing feed) in SOFT G64.  :data:`PROGRAMS` maps a
short name to the generator; :func:`write_programs` writes them as ``NAME.mpf``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

FEED_MM_MIN = 4800.0


def _program(title: str, spline_line: str, points: list[tuple[float, float, float]]) -> str:
    lines = [f"; vcnc optimality test path: {title}",
             "; written by tests/support/optimality_paths.py; starts at the program zero",
             "N10 G17 G90 G710 G94",
             f"N20 SOFT G64 F{FEED_MM_MIN:.0f}",
             f"N30 {spline_line}"]
    n = 40
    for x, y, z in points:
        lines.append(f"N{n} X{x:.5f} Y{y:.5f} Z{z:.5f}")
        n += 10
    lines.append(f"N{n} M30")
    return "\n".join(lines) + "\n"


def _from_zero(points: list[tuple[float, float, float]]) -> list[tuple[float, float, float]]:
    """The points shifted so the first one is the origin, which is then dropped (the tool's start)."""
    x0, y0, z0 = points[0]
    return [(x - x0, y - y0, z - z0) for x, y, z in points[1:]]


def lobes_cspline(n_points: int = 2000) -> str:
    """CSPLINE through ``n_points`` points of r(θ) = 50·(1 + 0.1·cos 7θ + 0.004·cos 41θ) mm,
    z = 3·sin 2θ mm, one full turn (the last point closes the curve back at the start)."""
    pts = []
    for k in range(n_points + 1):
        th = 2.0 * math.pi * k / n_points
        r = 50.0 * (1.0 + 0.1 * math.cos(7.0 * th) + 0.004 * math.cos(41.0 * th))
        pts.append((r * math.cos(th), r * math.sin(th), 3.0 * math.sin(2.0 * th)))
    return _program(f"{n_points}-point CSPLINE, lobes 7 and 41 per turn", "CSPLINE BAUTO EAUTO",
                    _from_zero(pts))


def sine_cspline(n_points: int = 1000) -> str:
    """CSPLINE through ``n_points`` points of y = 5·sin(2πx/25) mm, x = 0.2·k mm."""
    pts = [(0.2 * k, 5.0 * math.sin(2.0 * math.pi * 0.2 * k / 25.0), 0.0) for k in range(n_points + 1)]
    return _program(f"{n_points}-point CSPLINE sine, A 5 mm, wavelength 25 mm", "CSPLINE BAUTO EAUTO",
                    _from_zero(pts))


def lissajous_bspline(n_points: int = 800) -> str:
    """BSPLINE (degree 3) with ``n_points`` control points of
    (35·sin θ, 20·sin 2θ + 0.6·sin 13θ, 3·sin 3θ) mm, θ over one period (the figure closes at the start)."""
    pts = []
    for k in range(n_points + 1):
        th = 2.0 * math.pi * k / n_points
        pts.append((35.0 * math.sin(th), 20.0 * math.sin(2.0 * th) + 0.6 * math.sin(13.0 * th),
                    3.0 * math.sin(3.0 * th)))
    return _program(f"{n_points}-point BSPLINE figure eight with a 13-per-turn wave", "BSPLINE SD=3", _from_zero(pts))


PROGRAMS: dict[str, Callable[[], str]] = {
    "lobes_cspline": lobes_cspline,
    "sine_cspline": sine_cspline,
    "lissajous_bspline": lissajous_bspline,
}


def write_programs(folder: Path, names=None) -> dict[str, Path]:
    """Write the programs ``names`` (default: all of :data:`PROGRAMS`) as ``folder/NAME.mpf``."""
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name in names or PROGRAMS:
        path = folder / f"{name}.mpf"
        path.write_text(PROGRAMS[name]())
        out[name] = path
    return out
