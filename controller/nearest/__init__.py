"""Nearest points: query points (N, 3) mm -> their nearest points on a reference curve (``Projection``).

A geometry library below the stages: it must not import any stage, only numpy and scipy
(``controller.nc``, ``path``, ``planner``, ``ipo``, ``drives``, ``analysis``, ``compensation``,
``study``, ``cli``), so every stage may use it.

Input: the points, and the reference as a :class:`Curve`: a polyline (vertices (M, 3) mm along a
non-decreasing parameter s (M,) mm, with the NC line of each segment), optionally with the exact
curve r(s) it samples (``evaluate``).  Build a :class:`PolylineIndex` once to query it many
times.  Output: a :class:`Projection`: per point the distance (mm), the foot and its s, the
segment and its NC line.

    cam = Curve.from_points(points_mm, lines)                    # a CAM polyline
    d = project_to_polyline(samples_mm, cam).distance_mm         # exact point -> polyline
    path = Curve.from_samples(s, pos, line, evaluate=lambda s: p.evaluate(s, 0)[0])
    d = project_to_curve(cam.pos_mm, path).distance_mm           # refined on the exact curve

Modules: ``curve`` (Curve, Projection), ``segments`` (the clamped point-segment projection
every search uses), ``index`` (PolylineIndex, the k-d tree search with its certificate, the
ordered walk), ``window`` (search within ± w of a parameter hint), ``polyline`` (point ->
polyline), ``exact`` (point -> curve: Newton refinement on r(s)), ``local`` (the nearest point
near each point's own place on the reference, with a window derived from its distance to that
place: the measures of a run, whose cost does not grow when the path retraces itself).
"""

from controller.nearest.curve import Curve, Projection
from controller.nearest.exact import project, project_to_curve
from controller.nearest.index import PolylineIndex
from controller.nearest.local import LOCAL_REACH, home_points, local_window_mm, ordered_homes, project_local
from controller.nearest.polyline import project_to_polyline, segment_guess

__all__ = ["LOCAL_REACH", "Curve", "PolylineIndex", "Projection", "home_points", "local_window_mm", "ordered_homes",
           "project", "project_local", "project_to_curve", "project_to_polyline", "segment_guess"]
