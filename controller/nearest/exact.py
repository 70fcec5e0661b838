"""Point -> smooth curve: the polyline foot refined by Newton steps on the exact curve C(s).

When the polyline is a dense sample of a smooth curve C(s) (the controller's path), the chord
sag (κh²/8: 8 µm for h = 0.05 mm on a 40 µm corner radius) is not negligible at the micron.
Starting from the polyline foot (:func:`~controller.nearest.polyline.nearest_segments`), the
parameter is refined by a few vectorised Newton steps on g(s) = (C(s) − p)·C'(s) = 0, the
derivatives from central differences of ``evaluate`` (step 1e-3 of the local sample spacing;
iterations stop when s moves by less than 1e-10 mm), each step clamped to the bracket
[s_{i−1}, s_{i+2}] around the polyline's nearest segment i (3 evaluations per step, vectorised
in chunks of points; C at the last, sub-1e-11 mm step is extrapolated to first order).  A point
on a vertex is at distance 0 (the vertices lie on C).  The answer is the smaller of |C(s*) − p|
and the distances to the segment's two vertices (which lie on C), so it is never worse than the
vertex sampling.  It is the exact curve distance when the curve's closest point lies in that
bracket, which holds when the sample spacing is small against the curvature radius and the
distance (the usual case).
"""

from __future__ import annotations

import numpy as np

from controller.nearest.curve import Curve, Projection, as_points, readonly
from controller.nearest.index import PolylineIndex
from controller.nearest.polyline import nearest_segments, project_to_polyline
from controller.nearest.segments import DEFAULT_BUDGET_PAIRS, dot, norm2

_NEWTON_STEPS = 12
# points per vectorised pass of the refinement (its temporaries stay in cache)
_NEWTON_CHUNK = 32_768


def project_to_curve(points_mm: np.ndarray, reference: Curve | PolylineIndex, *,
                     s_hint_mm: np.ndarray | None = None, window_mm: float | np.ndarray | None = None,
                     budget_pairs: int = DEFAULT_BUDGET_PAIRS,
                     segment_guess: np.ndarray | None = None) -> Projection:
    """Distance of points to the smooth curve a dense polyline samples (Newton-refined).

    Parameters are those of :func:`~controller.nearest.polyline.project_to_polyline` (points
    (N, 3) mm); the reference must have ``evaluate``.  The polyline projection seeds a vectorised
    Newton refinement (module docstring).  A point that is one of the polyline's vertices is on
    the curve (distance 0, no refinement).

    Returns
    -------
    Projection
        ``foot_mm`` on the smooth curve and its ``s_mm``; ``segment`` and ``line`` of the
        polyline segment that seeded it.
    """
    curve = reference.curve if isinstance(reference, PolylineIndex) else reference
    if curve.evaluate is None:
        raise ValueError("project_to_curve: the reference Curve has no evaluate(s); "
                         "use project_to_polyline for a polyline reference")
    p = as_points(points_mm)
    seg, u = nearest_segments(p, reference, s_hint_mm, window_mm, budget_pairs, segment_guess)
    s_v, pos = curve.s_mm, curve.pos_mm
    out_d = np.zeros(len(p))
    s_a = np.take(s_v, seg)
    out_s = s_a + u * (np.take(s_v, seg + 1) - s_a)  # the polyline foot
    out_f = np.empty((len(p), 3))
    # points on a vertex: p = a gives w = 0, so u = 0 exactly; p = b gives w = d, so u = (d·d)·(1/d·d)
    # within an ulp of 1 (or 0 on a point segment): only those are compared coordinate by coordinate
    maybe = np.flatnonzero((u == 0.0) | (u >= 1.0 - 1e-9))
    pm, am, bm = (np.take(p, maybe, axis=0), np.take(pos, seg[maybe], axis=0),
                  np.take(pos, seg[maybe] + 1, axis=0))
    on_a = (pm[:, 0] == am[:, 0]) & (pm[:, 1] == am[:, 1]) & (pm[:, 2] == am[:, 2])
    on_b = ~on_a & (pm[:, 0] == bm[:, 0]) & (pm[:, 1] == bm[:, 1]) & (pm[:, 2] == bm[:, 2])
    at_a, at_b = maybe[on_a], maybe[on_b]
    out_s[at_a] = s_v[seg[at_a]]
    out_s[at_b] = s_v[seg[at_b] + 1]
    out_f[at_a], out_f[at_b] = am[on_a], bm[on_b]
    on_vertex = np.zeros(len(p), bool)
    on_vertex[at_a] = on_vertex[at_b] = True
    todo = np.flatnonzero(~on_vertex)
    everything = todo.size == len(p)
    chunk = max(1, min(budget_pairs, _NEWTON_CHUNK))
    for lo in range(0, todo.size, chunk):
        ids = slice(lo, lo + chunk) if everything else todo[lo:lo + chunk]
        q, sg = (p[ids], seg[ids]) if everything else (np.take(p, ids, axis=0), seg[ids])
        s, foot = _newton_refine(curve, q, sg, out_s[ids])
        # the smaller of |C(s) − p| and the two vertex distances (the first of equal ones)
        a_k, b_k = np.take(pos, sg, axis=0), np.take(pos, sg + 1, axis=0)
        best = norm2(foot - q)
        d_a, d_b = norm2(a_k - q), norm2(b_k - q)
        use_a = d_a < best
        best = np.where(use_a, d_a, best)
        use_b = d_b < best
        best = np.where(use_b, d_b, best)
        s[use_a], s[use_b] = s_v[sg[use_a]], s_v[sg[use_b] + 1]
        foot[use_a], foot[use_b] = a_k[use_a], b_k[use_b]
        out_d[ids], out_s[ids], out_f[ids] = np.sqrt(best), s, foot
    return Projection(readonly(out_d), readonly(out_s), readonly(seg), readonly(out_f),
                      readonly(curve.segment_line[seg]))


def _newton_refine(curve: Curve, p: np.ndarray, seg: np.ndarray, s0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Safeguarded Newton steps on g(s) = (C(s) − p)·C'(s) inside [s_{i−1}, s_{i+2}] -> (s, C(s)).

    The last step (below the tolerance) is taken as usual, and C there is extrapolated from the
    step's C and C' when the step is below 1e-11 mm (an error below 1e-11·|C'⁺ − C'⁻| mm even at
    a kink, ~δ²|C''| elsewhere), so the curve is evaluated 3 times per step, and once more only
    at the points with a larger last step or that never converge.
    """
    s_v = curve.s_mm
    n = s_v.size
    lo = np.take(s_v, np.maximum(seg - 1, 0))
    hi = np.take(s_v, np.minimum(seg + 2, n - 1))
    # difference step: 1e-3 of the sample spacing keeps the rounding of the second difference
    # (~4 eps |C| / step²) small; the first difference only moves the root by a negligible amount
    step = np.maximum(1e-3 * (np.take(s_v, seg + 1) - np.take(s_v, seg)), 1e-6 + 1e-12 * np.abs(s0))
    s = s0.copy()
    foot = np.empty((s.size, 3))
    active = None  # all points (the first step)
    exact = []  # points whose C(s) is evaluated at the end
    for _ in range(_NEWTON_STEPS):
        if active is None:
            sa, pa, step_a, lo_a, hi_a = s0, p, step, lo, hi
        else:
            sa, pa, step_a = s[active], np.take(p, active, axis=0), step[active]
            lo_a, hi_a = lo[active], hi[active]
        delta, c0, d1 = _newton_step(curve, pa, sa, step_a)
        s_new = np.clip(sa - delta, lo_a, hi_a)
        moved = s_new - sa
        c0 = c0 + moved[:, None] * d1  # C at s_new, to first order (kept where the step was tiny)
        # converged once the parameter moves by less than 1e-10 mm (a tenth of a nanometre)
        done = np.abs(delta) <= 1e-10 + 1e-13 * np.abs(s_new)
        evaluate = done & (np.abs(moved) > 1e-11)
        if active is None:
            s[:], foot[:] = s_new, c0
            exact.append(np.flatnonzero(evaluate))
            active = np.flatnonzero(~done)
        else:
            s[active], foot[active] = s_new, c0
            exact.append(active[evaluate])
            active = active[~done]
        if active.size == 0:
            break
    exact.append(active)
    exact = np.concatenate(exact)
    if exact.size:
        foot[exact] = np.asarray(curve.evaluate(s[exact]), dtype=float).reshape(-1, 3)
    return s, foot


def _newton_step(curve: Curve, p: np.ndarray, s: np.ndarray,
                 step: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Newton step for g(s) = 0 with central-difference derivatives of ``curve.evaluate``
    -> (step, C(s), C'(s)).

    With e± = ±(C(s ± h±) − C(s)) and r = C(s) − p: C' = (e+ + e−)/(h+ + h−), and
    r·C'' = 2 (r·e+/h+ − r·e−/h−)/(h+ + h−) (0 where a side is clipped at an end of the curve).
    """
    sm, sp = np.maximum(s - step, curve.s_mm[0]), np.minimum(s + step, curve.s_mm[-1])
    c0, cm, cp = (np.asarray(curve.evaluate(x), dtype=float).reshape(-1, 3) for x in (s, sm, sp))
    h_p, h_m, h = sp - s, s - sm, sp - sm
    e_p = cp - c0
    e_m = c0 - cm
    r = c0 - p
    r_p, r_m = dot(r, e_p), dot(r, e_m)
    d1 = e_p + e_m
    d1 /= h[:, None]
    g = (r_p + r_m) / h
    gauss = dot(d1, d1)
    with np.errstate(invalid="ignore", divide="ignore"):
        r_d2 = np.where((h_p > 0.0) & (h_m > 0.0), 2.0 * (r_p / h_p - r_m / h_m) / h, 0.0)
        dg = gauss + r_d2
        # beyond the centre of curvature g' <= 0 (a distance maximum nearby): Gauss-Newton
        dg = np.where(dg > 1e-6 * gauss, dg, gauss)
        return np.where(dg > 0.0, g / dg, 0.0), c0, d1


def project(points_mm: np.ndarray, reference: Curve | PolylineIndex, **kwargs) -> Projection:
    """Nearest points of ``points_mm`` (N, 3) mm on ``reference``: :func:`project_to_curve` if the
    reference has ``evaluate`` (an exact curve), else
    :func:`~controller.nearest.polyline.project_to_polyline` (same arguments); a Projection of N."""
    curve = reference.curve if isinstance(reference, PolylineIndex) else reference
    if curve.evaluate is not None:
        return project_to_curve(points_mm, reference, **kwargs)
    return project_to_polyline(points_mm, reference, **kwargs)
