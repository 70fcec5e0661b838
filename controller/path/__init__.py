"""Path geometry: blocks -> arc-length parameterised path (``build_path``).

    from controller.path import build_path, PathSettings
    path = build_path(program.blocks, PathSettings.from_machine(machine))
    pos, T, K, Q = path.evaluate(s_mm)          # vectorised, (N, 3) each
    lines = path.line_at(s_mm)                   # back to the NC program
    er = interpolation_error(path)               # Er against the CAM polyline

Modules: ``settings`` (PathSettings), ``lines_arcs`` (G0/G1/G2/G3),
``bsplines`` (BSPLINE, G5.2/G6.2 NURBS, G5/G5.1), ``interpolating``
(CSPLINE, ASPLINE), ``curves`` (piecewise rational polynomials),
``arclength`` (s(u), u(s)), ``frenet`` (T, K, Q), ``elements`` (vectorised
dispatch), ``blend`` (G641/G642/G645 corner rounding), ``builder``
(build_path), ``path`` (Path and its records),
``extent`` (bounding box), ``error`` (interpolation error Er).
"""

from controller.path.builder import build_path
from controller.path.error import ErrorZone, InterpolationError, cam_polyline, interpolation_error
from controller.path.path import KIND_NAMES, Joint, Path, PathElement, PathEvent
from controller.path.settings import ZERO_LENGTH_MM, PathSettings

__all__ = ["KIND_NAMES", "ZERO_LENGTH_MM", "ErrorZone", "InterpolationError", "Joint", "Path", "PathElement",
           "PathEvent", "PathSettings", "build_path", "cam_polyline", "interpolation_error"]
