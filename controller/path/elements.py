"""Path elements by family, and the vectorised dispatch from (element, local s) to geometry.

Three families: lines (:class:`~controller.path.lines_arcs.LineFamily`), arcs
(:class:`~controller.path.lines_arcs.ArcFamily`), both evaluated for all their
elements in one numpy pass, and spline curve segments (:class:`CurveSegment`,
one per element, each evaluated once per call for all its points).  A call on
N points therefore costs O(N) numpy work plus one Python step per *spline
element hit*, never per point.
"""

from __future__ import annotations

import numpy as np

from controller.path.arclength import ArcLengthTable
from controller.path.curves import PiecewiseCurve
from controller.path.frenet import freeze, s_derivatives
from controller.path.lines_arcs import ArcFamily, LineFamily

LINE, ARC, CURVE = 0, 1, 2


class CurveSegment:
    """A spline curve restricted to [u_a, u_b], parameterised by its arc length.

    Parameters
    ----------
    curve : PiecewiseCurve
    u_a, u_b : float
        Parameter range of this element.
    """

    def __init__(self, curve: PiecewiseCurve, u_a: float, u_b: float):
        self.curve = curve
        self.u_a, self.u_b = float(u_a), float(u_b)
        self.table = ArcLengthTable(curve, u_a, u_b)
        self.length_mm = self.table.length_mm

    def u_of_s(self, s_mm: np.ndarray, newton: bool = False) -> np.ndarray:
        """Curve parameter at local arc length ``s_mm`` (N,)."""
        return self.table.u_of_s(s_mm, newton=newton)

    def evaluate(self, s_mm: np.ndarray, order: int) -> list[np.ndarray]:
        """[pos, T, K, Q][:order + 1] at local arc length ``s_mm`` (N,), each (N, 3)."""
        u = self.u_of_s(s_mm)
        if self.u_b < self.curve.u_end:  # the end of a split element belongs to its own span
            u = np.minimum(u, np.nextafter(self.u_b, -np.inf))
        d = self.curve.derivatives(u, max(order, 1))
        if order == 0:
            return [d[0]]
        speed = np.sqrt(np.einsum("ij,ij->i", d[1], d[1]))
        stalled = speed <= 1e-12 * (1.0 + np.max(speed))
        if stalled.any():
            # zero speed (coincident control points): the tangent is the limit from
            # inside the element; the position stays at the exact parameter.
            width = self.u_b - self.u_a
            nudged = np.where(u[stalled] < 0.5 * (self.u_a + self.u_b), 1.0, -1.0) * 1e-7 * width
            dn = self.curve.derivatives(u[stalled] + nudged, max(order, 1))
            for k in range(1, len(d)):
                d[k][stalled] = dn[k]
        return [d[0]] + s_derivatives(d, order)


def sorted_lookup(starts: np.ndarray, s: np.ndarray, sorted_input: bool = False) -> np.ndarray:
    """Index of the last ``starts[k] <= s`` for each s, clipped to [0, len(starts) − 1].

    ``starts`` is non-decreasing (so at a start the item that begins there is found).  With
    ``sorted_input`` the caller guarantees that ``s`` is non-decreasing too: then only the
    starts between s[0] and s[-1] are searched, by locating them among the s (a merge), which
    is several times faster than a binary search per point and gives the same indices.
    """
    n = len(s)
    if not sorted_input or n < 64:
        k = np.searchsorted(starts, s, side="right")
        k -= 1
        return np.maximum(k, 0, out=k)
    lo = max(int(np.searchsorted(starts, s[0], side="right")) - 1, 0)
    hi = int(np.searchsorted(starts, s[-1], side="right"))
    # starts[lo + 1 : hi] lie in (s[0], s[-1]]: each moves the index up by one from its
    # first s at or after it on (np.searchsorted "left": the points before it are below it)
    first = np.searchsorted(s, starts[lo + 1 : max(hi, lo + 1)], side="left")
    k = np.bincount(first, minlength=n).astype(np.intp, copy=False)
    k[0] += lo
    return np.cumsum(k, out=k)


def _into(out: list[np.ndarray] | None, values: list[np.ndarray]) -> list[np.ndarray]:
    if out is None:
        return values
    for o, v in zip(out, values):
        o[...] = v
    return out


class Geometry:
    """All elements of a path: per element its family, index in the family, start and length.

    Parameters
    ----------
    family, member : (E,) int arrays
    s_start_mm, length_mm : (E,) float arrays
    lines, arcs : LineFamily, ArcFamily
    curves : list of CurveSegment
    """

    def __init__(self, family, member, s_start_mm, length_mm, lines: LineFamily, arcs: ArcFamily,
                 curves: list[CurveSegment]):
        self.family = np.asarray(family, np.int8)
        self.member = np.asarray(member, np.intp)
        self.s_start_mm = np.asarray(s_start_mm, float)
        self.length_mm = np.asarray(length_mm, float)
        self.lines, self.arcs, self.curves = lines, arcs, curves
        # per element and coordinate, the line's start and direction (0 for other elements),
        # so lines evaluate on every point of a call without selecting them
        is_line = self.family == LINE
        line_members = self.member[is_line]
        self._line_start = np.zeros((3, len(self.family)))
        self._line_dir = np.zeros((3, len(self.family)))
        self._line_start[:, is_line] = lines.start_mm[line_members].T
        self._line_dir[:, is_line] = lines.direction[line_members].T
        # the last element of the run of same-family elements that each element is in, so a
        # sorted call from e0 to e1 is within one family if e1 <= run_end[e0]
        ends = np.r_[np.flatnonzero(np.diff(self.family)), len(self.family) - 1].astype(np.intp)
        self._run_end = ends[np.searchsorted(ends, np.arange(len(self.family)))]
        freeze(self.family, self.member, self.s_start_mm, self.length_mm, self._line_start,
               self._line_dir, self._run_end)

    @property
    def n_elements(self) -> int:
        return len(self.family)

    def element_of(self, s_mm: np.ndarray, sorted_input: bool = False) -> np.ndarray:
        """Element index of path positions ``s_mm`` (an element owns [s_start, s_end)).

        ``sorted_input=True``: the caller guarantees ``s_mm`` is non-decreasing (faster lookup
        among the elements between s[0] and s[-1], same result; see :func:`sorted_lookup`).
        """
        s = np.asarray(s_mm, dtype=float)
        if self.n_elements == 0:
            return np.zeros(s.shape, np.intp)
        return sorted_lookup(self.s_start_mm, s, sorted_input)

    def evaluate(self, element: np.ndarray, s_local_mm: np.ndarray, order: int,
                 sorted_input: bool = False, out: list[np.ndarray] | None = None) -> list[np.ndarray]:
        """[pos, T, K, Q][:order + 1] at local arc length ``s_local_mm`` of elements ``element``.

        Non-decreasing ``element`` (``sorted_input=True`` promises it, else it is checked: one
        pass over ints) tells from its first and last element whether a call stays within one
        family (no masks then), and its spline points need no sort.  ``out``: order + 1 arrays
        (N, 3) to write the result into (and return).
        """
        n = len(element)
        if n == 0:
            return [np.empty((0, 3)) for _ in range(order + 1)] if out is None else out
        e0, e1 = int(element[0]), int(element[-1])
        if not sorted_input:
            sorted_input = e0 <= e1 and bool((element[1:] >= element[:-1]).all())
        if sorted_input and e1 <= self._run_end[e0]:  # a sorted call within one family
            only = int(self.family[e0])
            if only == ARC:
                return _into(out, self.arcs.evaluate(self.member.take(element), s_local_mm, order))
            with_lines = only == LINE
            arc_sel, curve_sel = None, (np.arange(n) if only == CURVE else None)
        else:
            fam = self.family.take(element)
            arc_sel, curve_sel = np.flatnonzero(fam == ARC), np.flatnonzero(fam == CURVE)
            if arc_sel.size == n:
                return _into(out, self.arcs.evaluate(self.member.take(element), s_local_mm, order))
            with_lines = arc_sel.size + curve_sel.size < n
        if out is None:
            out = [np.empty((n, 3)) for _ in range(order + 1)]
        if with_lines:  # on every point (0 off lines): the other families overwrite theirs
            for j in range(3):
                direction = self._line_dir[j].take(element)
                np.multiply(direction, s_local_mm, out=out[0][:, j])
                out[0][:, j] += self._line_start[j].take(element)
                if order >= 1:
                    out[1][:, j] = direction
            for k in range(2, order + 1):
                out[k].fill(0.0)
        if arc_sel is not None and arc_sel.size:
            values = self.arcs.evaluate(self.member.take(element.take(arc_sel)), s_local_mm.take(arc_sel),
                                        order)
            for k in range(order + 1):
                out[k][arc_sel] = values[k]
        if curve_sel is not None and curve_sel.size:
            self._evaluate_curves(element, s_local_mm, order, curve_sel, sorted_input, out)
        return out

    def _evaluate_curves(self, element, s_local_mm, order, sel, sorted_input, out) -> None:
        el = element.take(sel)
        if el[0] == el[-1] and (sorted_input or np.all(el == el[0])):
            groups = [(el[0], sel)]
        else:
            order_idx = np.arange(len(el)) if sorted_input else np.argsort(el, kind="stable")
            sorted_el = el[order_idx]
            cuts = np.flatnonzero(np.diff(sorted_el)) + 1
            groups = [(sorted_el[g[0]], sel[order_idx[g]]) for g in np.split(np.arange(len(el)), cuts)]
        for e, pts in groups:
            values = self.curves[self.member[e]].evaluate(s_local_mm[pts], order)
            for k in range(order + 1):
                out[k][pts] = values[k]
