"""Bounding box of a path: exact for lines, circles and spline curves.

A spline element's coordinate x_i(u) has its extremes at the element's ends or where
dx_i/du = 0.  Per polynomial span that is a root of a polynomial: for polynomial curves
the derivative of the coordinate itself (degree ≤ 3: a quadratic, solved in closed form
for all spans at once), for rational curves r = A/w the numerator A_i'·w − A_i·w' of the
derivative (:meth:`scipy.interpolate.PPoly.roots`).  The candidates are these roots, the
breakpoints and the element ends that lie in an element; the box is the min/max of the
curve points there.  All elements on one curve (e.g. every corner blend of a path, which
share one curve) are handled in one vectorised pass.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PPoly

from controller.path.elements import ARC, CURVE, LINE
from controller.path.piecewise import PiecewiseCurve


def _quadratic_roots(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Real roots of a·t² + b·t + c (any shape), two per entry, NaN where there is none.

    The stable form q = −(b + sign(b)·√disc)/2, t = q/a and c/q; a slightly negative
    discriminant from rounding (a double root) counts as zero; a = 0 gives the linear root.
    """
    disc = b * b - 4.0 * a * c
    disc = np.where((disc < 0) & (disc >= -1e-12 * (b * b + np.abs(4.0 * a * c))), 0.0, disc)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = -0.5 * (b + np.where(b >= 0, 1.0, -1.0) * np.sqrt(disc))
        return np.stack([q / a, c / q])


def _trimmed(c: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Power-basis coefficients (k, m) with rounding-level terms (on spans of width h) set to 0."""
    powers = h[None, :] ** np.arange(len(c) - 1, -1, -1)[:, None]
    size = np.abs(c) * powers
    return np.where(size < 1e-13 * size.max(axis=0, keepdims=True), 0.0, c)


def _stationary(curve: PiecewiseCurve) -> tuple[np.ndarray, np.ndarray]:
    """Parameters where some coordinate of ``curve`` has dx/du = 0 inside a span, and their spans."""
    x = curve.breaks_u
    h = np.diff(x)
    if not curve.rational and curve.degree <= 3:
        dc = curve.coefficients(1)  # (degree, m, 3): the derivative, highest power first
        dc = np.concatenate([np.zeros((3 - len(dc),) + dc.shape[1:]), dc]) if len(dc) < 3 else dc
        t = _quadratic_roots(dc[0], dc[1], dc[2])  # (2, m, 3)
        inside = np.isfinite(t) & (t > 0) & (t < h[None, :, None])
        span = np.broadcast_to(np.arange(len(h))[None, :, None], t.shape)[inside]
        return x[span] + t[inside], span
    if curve.rational:  # d(A_i/w)/du = (A_i'·w − A_i·w')/w²: the numerator, degree 2p − 1 (2p − 2)
        a, da = curve.coefficients(0), curve.coefficients(1)  # highest power first: a[j] ~ t^(p−j), da[i] ~ t^(p−1−i)
        n = np.zeros((len(a) + len(da) - 1,) + a.shape[1:2] + (3,))
        for i in range(len(da)):
            for j in range(len(a)):  # both products are t^(2p−1−i−j)
                n[i + j] += da[i][:, :3] * a[j][:, 3:4] - a[j][:, :3] * da[i][:, 3:4]
    else:
        n = curve.coefficients(1)
    roots = []
    for axis in range(3):
        c = _trimmed(n[:, :, axis], h)
        r = PPoly(c, x).roots(discontinuity=False, extrapolate=False)
        roots.append(r[np.isfinite(r)])
    roots = np.concatenate(roots)
    return roots, np.clip(np.searchsorted(x, roots, side="right") - 1, 0, len(h) - 1)


def _curve_candidates(curve: PiecewiseCurve, u_a: np.ndarray, u_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parameters (M,) of the candidate extremes of the elements [u_a[k], u_b[k]] of ``curve``,
    and the element k (M,) each belongs to (see :func:`curve_extremes`)."""
    u_a, u_b = np.asarray(u_a, float), np.asarray(u_b, float)
    order = np.argsort(u_a, kind="stable")
    lo, hi = u_a[order], u_b[order]
    x = curve.breaks_u
    roots, span = _stationary(curve)
    left = np.nextafter(x[1:], -np.inf)
    roots = np.minimum(roots, left[span])
    inner = np.concatenate([x, left, roots])
    k = np.maximum(np.searchsorted(lo, inner, side="right") - 1, 0)
    keep = (inner >= lo[k]) & ((inner < hi[k]) | ((inner == hi[k]) & (inner == curve.u_end)))
    ends = np.where(u_b < curve.u_end, np.nextafter(u_b, -np.inf), u_b)
    element = np.arange(len(u_a))
    return np.concatenate([u_a, ends, inner[keep]]), np.concatenate([element, element, order[k[keep]]])


def curve_extremes(curve: PiecewiseCurve, u_a: np.ndarray, u_b: np.ndarray) -> np.ndarray:
    """Candidate extreme points (M, 3) of the elements [u_a[k], u_b[k]] of ``curve`` (non-overlapping).

    Every axis-wise minimum and maximum of the elements is among them (exact up to rounding).
    A curve may jump at a breakpoint (the shared curve of the blends does, between two
    blends): every span is evaluated on its own side, as the elements are (an element's
    end, a span's end and a root near it are taken as the limit from the left).
    """
    return curve.derivatives(_curve_candidates(curve, u_a, u_b)[0], 0)[0]


def element_extremes(path) -> tuple[np.ndarray, np.ndarray]:
    """Candidate extreme points of every element of ``path`` and the element of each.

    Returns ``(points_mm (P, 3), element (P,))``: the element ends, an arc's points at the
    axis-parallel extremes of its circle, a curve element's stationary points and breakpoints
    (:func:`curve_extremes`).  Every axis-wise minimum and maximum of an element over its
    length is among its points, so a box or a limit checked on them holds on the whole path.
    """
    geo = path.geometry
    family, member = geo.family, geo.member
    points, elements = [np.empty((0, 3))], [np.empty(0, np.intp)]
    for fam in (LINE, ARC):
        sel = np.flatnonzero(family == fam)
        if not sel.size:
            continue
        element_of = np.empty(sel.size, np.intp)
        element_of[member[sel]] = sel
        if fam == LINE:
            lines = geo.lines
            points += [lines.start_mm, lines.start_mm + lines.length_mm[:, None] * lines.direction]
            elements += [element_of, element_of]
        else:
            idx, u = geo.arcs.extreme_parameters()
            points.append(geo.arcs.derivatives(idx, u, 0)[0])
            elements.append(element_of[idx])
    by_curve: dict[int, list] = {}  # the elements on each curve: curve, u_a, u_b, element
    for e in np.flatnonzero(family == CURVE):
        seg = geo.curves[member[e]]
        entry = by_curve.setdefault(id(seg.curve), [seg.curve, [], [], []])
        entry[1].append(seg.u_a)
        entry[2].append(seg.u_b)
        entry[3].append(e)
    for curve, u_a, u_b, element in by_curve.values():
        u, k = _curve_candidates(curve, np.array(u_a), np.array(u_b))
        points.append(curve.derivatives(u, 0)[0])
        elements.append(np.array(element, np.intp)[k])
    return np.concatenate(points), np.concatenate(elements)


def path_bounds(path) -> tuple[np.ndarray, np.ndarray]:
    """(min_mm (3,), max_mm (3,)) over all elements of ``path`` (and its start)."""
    pts = np.concatenate([path.start_mm[None, :], element_extremes(path)[0]])
    return pts.min(axis=0), pts.max(axis=0)
