"""G0 moves as the machine makes them: "dog-leg" rapids, each axis at its own rate.

With ``controller.rapid_mode = "dog_leg"`` a G0 does not interpolate the axes: every axis
starts together and runs at its own rapid rate (``axes.<a>.rapid_mm_s``) until it reaches its
end, so the tool path is a polyline whose breakpoints are where the axes arrive.  From
``start`` to ``end`` with Δ_i = end_i − start_i and rate r_i, axis i arrives at
t_i = |Δ_i| / r_i; at time t the position is

    p_i(t) = start_i + sign(Δ_i) · min(r_i · t, |Δ_i|),

so between two arrival times the moving axes go along (±r_i): each leg is straight and its
speed, with every moving axis at its rate, is what
:meth:`machine_models.MachineModel.rapid_speed_mm_s` gives for the leg's tangent.  (The
interpolated mode keeps one straight line per G0; its speed is the same function, capped by
the path rate ``controller.rapid_feed_mm_s``.)
"""

from __future__ import annotations

import math

from controller.nc.blocks import Vec3
from controller.path.settings import ZERO_LENGTH_MM


def dog_leg_points(start: Vec3, end: Vec3, rates_mm_s: tuple[float, float, float]) -> list[Vec3]:
    """The polyline of a dog-leg G0 from ``start`` to ``end`` (mm): the start, the points where
    an axis arrives (those that differ from the previous point by more than
    ``ZERO_LENGTH_MM``), and the end; ``rates_mm_s`` are the axes' rapid rates (mm/s, > 0)."""
    delta = [e - s for s, e in zip(start, end)]
    arrivals = sorted({abs(d) / r for d, r in zip(delta, rates_mm_s) if d != 0.0})
    points = [tuple(start)]
    for t in arrivals[:-1]:
        p = tuple(e if abs(d) <= r * t else s + math.copysign(r * t, d)  # an arrived axis is at its end
                  for s, e, d, r in zip(start, end, delta, rates_mm_s))
        if math.dist(p, points[-1]) > ZERO_LENGTH_MM:
            points.append(p)
    if math.dist(end, points[-1]) > ZERO_LENGTH_MM or len(points) == 1:
        points.append(tuple(end))
    else:
        points[-1] = tuple(end)
    return points
