"""The controller's path of one program -> a ``matplotlib.figure.Figure`` (``vcnc path --plot``).

Two views (top XY, front XZ) with equal scaling: the path coloured by interpolation type
(dashed grey where it is a rapid move) over the programmed points.  The path is drawn from
:func:`controller.path.export.plot_samples`, which keeps every element boundary and the
curvature peaks; a dense CAM raster is drawn with small light markers under the path.
"""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from controller.path import KIND_NAMES, Path, cam_polyline
from controller.path.export import plot_samples

#: Colour of each interpolation type (every name of ``controller.path.KIND_NAMES``).
KIND_COLOURS = {
    "line": "#555555", "arc": "#1f77b4", "bspline": "#d62728", "cspline": "#2ca02c",
    "aspline": "#9467bd", "cubic_bezier": "#ff7f0e", "quadratic_bspline": "#8c564b", "nurbs": "#e377c2",
    "blend": "#bcbd22",
}
RAPID_COLOUR = "#bbbbbb"
#: Most path samples and programmed points drawn.
PLOT_POINTS = 200_000
#: Above this many programmed points they are drawn small and light (a CAM raster).
DENSE_POINTS = 2_000


def path_figure(path: Path, title: str = "", max_points: int = PLOT_POINTS) -> Figure:
    """The programmed points and the path coloured by interpolation type, XY and XZ views.

    Parameters
    ----------
    path : controller.path.Path
        The controller's path (mm).
    title : str
        Figure title ("" for none).
    max_points : int
        At most this many path samples (:func:`controller.path.export.plot_samples`: every
        element boundary and the curvature peaks are kept) and programmed points are drawn.

    Returns
    -------
    Figure
        Two panels, equal scaling in mm.
    """
    s, pos, element = plot_samples(path, max_points)
    mid = path.element_at(0.5 * (s[1:] + s[:-1])) if len(s) > 1 else np.zeros(0, np.intp)
    code = path.element_table.kind_code[mid] if mid.size else np.zeros(0, np.intp)
    rapid = path.element_table.rapid[mid] if mid.size else np.zeros(0, bool)
    points = cam_polyline(path)[0]
    fig = Figure(figsize=(13, 6.5), layout="constrained")
    views = ((0, 1, "X mm", "Y mm", "top view (XY)"), (0, 2, "X mm", "Z mm", "front view (XZ)"))
    for n, (a, b, xl, yl, name) in enumerate(views):
        ax = fig.add_subplot(1, 2, n + 1)
        segs = np.stack([pos[:-1][:, [a, b]], pos[1:][:, [a, b]]], axis=1)
        handles = []
        for c in np.unique(code):
            for is_rapid in (False, True):
                sel = (code == c) & (rapid == is_rapid)
                if not sel.any():
                    continue
                colour = RAPID_COLOUR if is_rapid else KIND_COLOURS[KIND_NAMES[c]]
                ax.add_collection(LineCollection(segs[sel], colors=colour, linewidths=1.0, zorder=2,
                                                 linestyles="--" if is_rapid else "-"))
                label = "rapid" if is_rapid else KIND_NAMES[c]
                handles.append(Line2D([], [], color=colour, ls="--" if is_rapid else "-", label=label))
        stride = max(1, len(points) // max_points)
        dense = len(points) > DENSE_POINTS  # CAM rasters: small, light markers under the path
        ax.plot(points[::stride, a], points[::stride, b], ".", ms=0.8 if dense else 2.5, zorder=1,
                color="black", alpha=0.3 if dense else 1.0, label="programmed points")
        handles.append(Line2D([], [], ls="", marker=".", color="black", label="programmed points"))
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
        ax.set(xlabel=xl, ylabel=yl, title=name)
        ax.grid(True, lw=0.3)
        if n == 0:
            ax.legend(handles=handles, loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def figure_formats() -> dict[str, str]:
    """The file suffixes a figure can be saved as (``"png"``, ``"pdf"``, ...) and their names."""
    return dict(Figure().canvas.get_supported_filetypes())
