"""Lines and circular/helical arcs: block -> geometry, and batched evaluation along s.

Arc conventions (ISO 6983 / RS274NGC, as LinuxCNC and Sinumerik use them)
--------------------------------------------------------------------------
The plane gives (first, second, normal) axes: G17 (X, Y, Z), G18 (Z, X, Y),
G19 (Y, Z, X).  Each triple is right-handed (first × second = normal), so
G3 turns counter-clockwise from the first axis towards the second, seen from
the + normal side looking down (G18: seen from +Y), and G2 clockwise.
Motion along the normal axis is linear in the angle (helix).

* Centre form (I J K, ``ArcData.center_mm``): the start and end radii must
  agree within ``arc_radius_tolerance_mm``, else :class:`NcProgramError`.
  Within tolerance the radius changes linearly with the angle from the start
  to the end radius (a slight spiral, as LinuxCNC does), so the arc ends
  exactly at the programmed point and keeps the programmed centre.  Start ==
  end in the plane means a full circle.
* Radius form (CR= / R): R > 0 is the arc of at most 180°, R < 0 the arc of
  more than 180°.  A chord longer than 2|R| by at most the tolerance gives a
  half circle; longer is an error.
* ``ArcData.turns`` adds whole turns in the direction of motion.

Arcs are evaluated in closed form on u ∈ [0, 1] (the fraction of the sweep):
ρ(u) = r0 + Δr·u, θ(u) = θ0 + φ·u, n(u) = n0 + Δn·u.  For Δr = 0 the speed is
constant and s = L·u exactly; a spiral has s(u) in closed form (``spiral_s_of_u``,
in a form that does not cancel as Δr → 0) and solves u(s) by Newton's method from a
quadratic start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from controller.errors import NcProgramError
from controller.nc.blocks import Block, Motion
from controller.path.frenet import freeze, s_derivatives
from controller.path.settings import ZERO_LENGTH_MM

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class ArcGeometry:
    """One resolved G2/G3 (angles in rad, lengths in mm, plane coordinates of the centre)."""

    axes: tuple[int, int, int]  # (first, second, normal) indices into (x, y, z)
    center_a_mm: float
    center_b_mm: float
    theta0_rad: float  # start angle, from the first axis towards the second
    sweep_rad: float  # signed: > 0 counter-clockwise (G3), < 0 clockwise (G2)
    r0_mm: float  # start radius
    dr_mm: float  # end radius − start radius (0 for an exact circle)
    n0_mm: float  # normal-axis coordinate at the start
    dn_mm: float  # normal-axis travel (helix)
    length_mm: float


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _radius_centre(block: Block, sa, sb, ea, eb, tol_mm: float) -> tuple[float, float]:
    """Centre (plane coordinates) of a radius-form arc; sign rule R > 0: ≤ 180°."""
    radius = block.arc.radius_mm
    dx, dy = ea - sa, eb - sb
    chord = math.hypot(dx, dy)
    word = block.motion.value
    if chord <= ZERO_LENGTH_MM:
        raise NcProgramError(
            "a full circle cannot be programmed with a radius: use a centre", block.loc, word
        )
    half, rr = 0.5 * chord, abs(radius)
    if half > rr + tol_mm:
        raise NcProgramError(
            f"{block.motion.value} radius {_fmt(rr)} mm is too small for the end point: half the "
            f"chord is {_fmt(half)} mm (tolerance {_fmt(tol_mm)} mm)",
            block.loc,
            word,
        )
    h = math.sqrt(max(rr * rr - half * half, 0.0))
    # Centre to the right of the chord for (G2, R > 0) and (G3, R < 0).
    side = 1.0 if (block.motion is Motion.ARC_CW) == (radius > 0) else -1.0
    return 0.5 * (sa + ea) + side * h * dy / chord, 0.5 * (sb + eb) - side * h * dx / chord


def resolve_arc(block: Block, tol_mm: float) -> ArcGeometry:
    """Resolve and check a G2/G3 block.

    Parameters
    ----------
    block : Block
        ``motion`` ARC_CW or ARC_CCW with ``arc`` set.
    tol_mm : float
        Allowed start/end radius mismatch, mm.

    Raises
    ------
    NcProgramError
        Radius mismatch, radius too small, start on the centre, full circle with R.
    """
    if block.arc is None:
        raise NcProgramError(f"{block.motion.value} without centre or radius", block.loc)
    a, b, n = block.modal.plane.axes
    start, end = block.start_mm, block.end_mm
    sa, sb, ea, eb = start[a], start[b], end[a], end[b]
    if block.arc.center_mm is not None:
        ca, cb = block.arc.center_mm[a], block.arc.center_mm[b]
    else:
        ca, cb = _radius_centre(block, sa, sb, ea, eb, tol_mm)
    r0, r1 = math.hypot(sa - ca, sb - cb), math.hypot(ea - ca, eb - cb)
    if r0 <= ZERO_LENGTH_MM:
        raise NcProgramError(
            f"{block.motion.value} starts at its centre (radius 0)", block.loc, block.motion.value
        )
    if abs(r1 - r0) > tol_mm:
        raise NcProgramError(
            f"{block.motion.value} end point is not on the arc: radius differs by "
            f"{_fmt(abs(r1 - r0))} mm (start radius {_fmt(r0)} mm, end radius {_fmt(r1)} mm, "
            f"tolerance {_fmt(tol_mm)} mm)",
            block.loc,
            block.motion.value,
        )
    theta0 = math.atan2(sb - cb, sa - ca)
    theta1 = math.atan2(eb - cb, ea - ca)
    full = math.hypot(ea - sa, eb - sb) <= ZERO_LENGTH_MM
    if block.motion is Motion.ARC_CCW:
        sweep = TWO_PI if full else (theta1 - theta0) % TWO_PI
        sweep += TWO_PI * block.arc.turns
    else:
        sweep = -TWO_PI if full else -((theta0 - theta1) % TWO_PI)
        sweep -= TWO_PI * block.arc.turns
    if full:
        r1 = r0
    dn = end[n] - start[n]
    geom = ArcGeometry((a, b, n), ca, cb, theta0, sweep, r0, r1 - r0, start[n], dn, 0.0)
    return replace(geom, length_mm=_arc_length(geom))


def _arc_length(g: ArcGeometry) -> float:
    if g.dr_mm == 0.0:
        return math.hypot(g.r0_mm * g.sweep_rad, g.dn_mm)
    # spiral_s_of_u at u = 1, in floats
    phi, r0, r1 = g.sweep_rad, g.r0_mm, g.r0_mm + g.dr_mm
    c = g.dr_mm * g.dr_mm + g.dn_mm * g.dn_mm
    s0, s1 = math.sqrt(c + (phi * r0) ** 2), math.sqrt(c + (phi * r1) ** 2)
    ratio = (r0 + r1) / (r1 * s0 + r0 * s1)
    z = phi * g.dr_mm * ratio
    asinh_z_over_z = math.asinh(z) / z if z != 0.0 else 1.0
    xs, ss = phi * (r0 + r1), s0 + s1
    return 0.5 * (0.5 * ss + 0.5 * (xs * xs) / ss + c * ratio * asinh_z_over_z)


def spiral_s_of_u(u, s0, phi, dr, r0, c):
    """Arc length ∫_0^u σ of the spiral ρ = r0 + dr·u, θ = θ0 + φ·u (+ helix), and σ(u).

    The speed is σ = sqrt(c + x²) with x = φ·ρ(u) and c = dr² + dn² > 0, so
    s(u) = (F(x(u)) − F(x0)) / (φ·dr) with F(x) = (x·sqrt(c + x²) + c·asinh(x/√c)) / 2.
    That difference cancels catastrophically as dr → 0; it is evaluated here in the
    rewritten form (x0 = φ·r0, S = σ(u), S0 = σ(0), Δx = φ·dr·u)

        x·S − x0·S0 = Δx·((S + S0)/2 + (x + x0)² / (2(S + S0))),
        asinh(x/√c) − asinh(x0/√c) = asinh(z),   z = Δx·(ρ + r0) / (ρ·S0 + r0·S),

    (the second from asinh a − asinh b = asinh(a·sqrt(1 + b²) − b·sqrt(1 + a²))), with
    asinh(z)/z → 1 for z → 0.  ρ, r0 ≥ 0 on the arc, so every term is ≥ 0: a few ulps of
    relative error for any dr, no subtraction of nearly equal numbers anywhere.

    Parameters
    ----------
    u : array
        Sweep fractions.
    s0, phi, dr, r0, c : arrays or floats
        σ(0), φ, dr, r0 and dr² + dn² of each point's arc (broadcast with u).

    Returns
    -------
    (s, sigma) : arrays
        Arc length from the start (mm) and the speed ds/du (mm) at u.
    """
    rho = r0 + dr * u
    x = phi * rho
    sigma = np.sqrt(c + x * x)
    rsum = rho + r0
    ratio = rsum / (rho * s0 + r0 * sigma)  # > 0: ρ, r0 ≥ 0, σ, σ0 > 0 (c > 0)
    z = (phi * dr * u) * ratio
    zero = z == 0.0
    g = np.arcsinh(z) / (z + zero) + zero  # asinh(z)/z, 1 at z = 0
    ss = sigma + s0
    xs = phi * rsum
    s = (0.5 * u) * (0.5 * ss + 0.5 * (xs * xs) / ss + c * ratio * g)
    return s, sigma


class LineFamily:
    """All straight elements of a path, evaluated together.

    Parameters
    ----------
    starts_mm, ends_mm : (M, 3) arrays
    """

    def __init__(self, starts_mm: np.ndarray, ends_mm: np.ndarray):
        self.start_mm = np.asarray(starts_mm, float).reshape(-1, 3)
        delta = np.asarray(ends_mm, float).reshape(-1, 3) - self.start_mm
        self.length_mm = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        self.direction = delta / np.where(self.length_mm > 0, self.length_mm, 1.0)[:, None]
        freeze(self.start_mm, self.length_mm, self.direction)

    def evaluate(self, idx: np.ndarray, s_mm: np.ndarray, order: int) -> list[np.ndarray]:
        """[pos, T, K, Q][:order + 1] at local arc length ``s_mm`` of lines ``idx``."""
        t = self.direction[idx]
        if order == 0:
            t *= s_mm[:, None]
            t += self.start_mm[idx]
            return [t]
        out = [self.start_mm[idx] + s_mm[:, None] * t]
        if order >= 1:
            out.append(t.copy())
        out.extend(np.zeros_like(t) for _ in range(2, order + 1))
        return out


_ROWS = ("phi", "dr", "r0", "theta0", "ca", "cb", "n0", "dn", "length", "sigma0", "sigma1", "c",
         "spiral", "iterate")  # rows of ArcFamily._table
(_PHI, _DR, _R0, _THETA0, _CA, _CB, _N0, _DN, _LENGTH, _SIGMA0, _SIGMA1, _C, _SPIRAL,
 _ITERATE) = range(len(_ROWS))


def _newton(uu, target, length, cols):
    """Newton on spiral_s_of_u(u, *cols) = target until within 1e-13·L + 1e-12 mm, plus one step."""
    tol = 1e-13 * length + 1e-12
    for _ in range(30):
        s, sigma = spiral_s_of_u(uu, *cols)
        f = s - target
        done = np.all(np.abs(f) <= tol)
        uu = uu - f / sigma  # the last step too: u to rounding
        np.minimum(np.maximum(uu, 0.0, out=uu), 1.0, out=uu)
        if done:
            break
    return uu


class ArcFamily:
    """All arcs of a path, evaluated together (closed form, vectorised across arcs)."""

    def __init__(self, arcs: list[ArcGeometry]):
        def col(name, dtype=float):
            return np.array([getattr(g, name) for g in arcs], dtype=dtype)

        self.axes = np.array([g.axes for g in arcs], dtype=np.intp).reshape(-1, 3)
        self.ca, self.cb = col("center_a_mm"), col("center_b_mm")
        self.theta0, self.sweep = col("theta0_rad"), col("sweep_rad")
        self.r0, self.dr = col("r0_mm"), col("dr_mm")
        self.n0, self.dn = col("n0_mm"), col("dn_mm")
        self.length_mm = col("length_mm")
        self.spiral = self.dr != 0.0
        # spiral arc length (spiral_s_of_u): c = dr² + dn², σ(0) and σ(1)
        self._c = self.dr**2 + self.dn**2
        self._sigma0 = np.sqrt(self._c + (self.sweep * self.r0) ** 2)
        self._sigma1 = np.sqrt(self._c + (self.sweep * (self.r0 + self.dr)) ** 2)
        # The speed is nearly linear in u: |σ''| ≤ (φ·dr)²·c / σ_min³, so the start
        # s ≈ σ0·u + (σ1 − σ0)·u²/2 is off by e0 ≤ max|σ''|/8, and one Newton step (|σ'| ≤ |φ·dr|)
        # leaves e1 ≤ σ_max·|φ·dr|·e0² / (2·σ_min³).  Arcs where e1 is not below 1e-16·L
        # go on iterating; the others (dr ≪ r, the usual case) stop after that one step.
        rho = np.minimum(self.r0, self.r0 + self.dr), np.maximum(self.r0, self.r0 + self.dr)
        sig_min, sig_max = (np.sqrt(self._c + (self.sweep * r) ** 2) for r in rho)
        with np.errstate(divide="ignore", invalid="ignore"):
            e0 = (self.sweep * self.dr) ** 2 * self._c / sig_min**3 / 8.0
            e1 = sig_max * np.abs(self.sweep * self.dr) * e0**2 / (2.0 * sig_min**3)
        self._iterate = self.spiral & ~(e1 <= 1e-16 * self.length_mm)
        self._n_iterate = int(self._iterate.sum())
        planes = np.unique(self.axes, axis=0)
        self._plane = tuple(int(k) for k in planes[0]) if len(planes) == 1 else None  # shared axes
        # everything a point needs, one row per quantity: one gather per call (see _ROWS)
        self._table = np.stack([self.sweep, self.dr, self.r0, self.theta0, self.ca, self.cb, self.n0,
                                self.dn, self.length_mm, self._sigma0, self._sigma1, self._c,
                                self.spiral, self._iterate]).reshape(len(_ROWS), -1)
        freeze(self.axes, self.ca, self.cb, self.theta0, self.sweep, self.r0, self.dr, self.n0,
               self.dn, self.length_mm, self.spiral, self._c, self._sigma0, self._sigma1, self._iterate,
               self._table)

    def _rows(self, idx: np.ndarray) -> np.ndarray:
        return self._table.take(idx, axis=1)

    @staticmethod
    def _spiral_rows(tab: np.ndarray):
        """The points of a gathered table that lie on spirals (None: none; a slice: all)."""
        spiral = tab[_SPIRAL] != 0.0
        n_sp = int(np.count_nonzero(spiral))
        if n_sp == 0:
            return None
        return slice(None) if n_sp == len(spiral) else np.flatnonzero(spiral)

    def s_of_u(self, idx: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Arc length from the start of arcs ``idx`` to sweep fraction ``u``, mm (closed form)."""
        tab = self._rows(idx)
        u = np.asarray(u, dtype=float)
        s = tab[_LENGTH] * u
        sp = self._spiral_rows(tab)
        if sp is not None:
            t = tab[:, sp]
            s[sp] = spiral_s_of_u(u[sp], t[_SIGMA0], t[_PHI], t[_DR], t[_R0], t[_C])[0]
        return s

    def u_of_s(self, idx: np.ndarray, s_mm: np.ndarray) -> np.ndarray:
        """Sweep fraction at local arc length ``s_mm`` (exact for circles, Newton for spirals).

        Spirals start from the inverse of s ≈ σ0·u + (σ1 − σ0)·u²/2 and take one Newton step
        on the closed-form s(u), which is exact to rounding when dr ≪ r (see ``__init__``);
        other spirals iterate until |s(u) − s| ≤ 1e-13·L + 1e-12 mm, and take one more step.
        """
        return self._u_of_s(self._rows(idx), s_mm)

    def _u_of_s(self, tab: np.ndarray, s_mm: np.ndarray) -> np.ndarray:
        u = s_mm / tab[_LENGTH]
        np.minimum(np.maximum(u, 0.0, out=u), 1.0, out=u)
        sp = self._spiral_rows(tab)
        if sp is None:
            return u
        t, target = tab[:, sp], s_mm[sp]
        sig0, phi, dr, r0, c = t[_SIGMA0], t[_PHI], t[_DR], t[_R0], t[_C]
        disc = sig0 * sig0 + 2.0 * (t[_SIGMA1] - sig0) * target
        uu = 2.0 * target / (sig0 + np.sqrt(np.maximum(disc, 0.0, out=disc)))
        s, sigma = spiral_s_of_u(np.minimum(np.maximum(uu, 0.0, out=uu), 1.0, out=uu), sig0, phi, dr, r0, c)
        uu -= (s - target) / sigma
        np.minimum(np.maximum(uu, 0.0, out=uu), 1.0, out=uu)
        if self._n_iterate:
            it = np.flatnonzero(t[_ITERATE])
            if it.size:
                tt = t[:, it]
                uu[it] = _newton(uu[it], target[it], tt[_LENGTH],
                                 (tt[_SIGMA0], tt[_PHI], tt[_DR], tt[_R0], tt[_C]))
        uu[target >= t[_LENGTH]] = 1.0  # the end point exactly
        u[sp] = uu
        return u

    def _place(self, idx: np.ndarray, va, vb, vn) -> np.ndarray:
        """(N, 3) vectors from their (first, second, normal) plane components."""
        v = np.empty((len(idx), 3))
        if self._plane is not None:  # one plane for all arcs: column writes
            a, b, n = self._plane
            v[:, a], v[:, b], v[:, n] = va, vb, vn
        else:
            rows, ax = np.arange(len(idx)), self.axes[idx]
            v[rows, ax[:, 0]], v[rows, ax[:, 1]], v[rows, ax[:, 2]] = va, vb, vn
        return v

    def derivatives(self, idx: np.ndarray, u: np.ndarray, order: int) -> list[np.ndarray]:
        """[r, r1, r2, r3][:order + 1] with respect to the sweep fraction u, each (N, 3)."""
        return self._derivatives(idx, self._rows(idx), u, order)

    def _derivatives(self, idx, tab, u, order):
        phi, dr, dn = tab[_PHI], tab[_DR], tab[_DN]
        rho = tab[_R0] + dr * u
        theta = tab[_THETA0] + phi * u
        c, s = np.cos(theta), np.sin(theta)
        out = [self._place(idx, rho * c + tab[_CA], rho * s + tab[_CB], tab[_N0] + dn * u)]
        # in-plane vectors as (first, second) coefficients of e = (c, s) and e_perp = (-s, c)
        for k in range(1, order + 1):
            if k == 1:
                along_e, along_perp = dr, rho * phi
            elif k == 2:
                along_e, along_perp = -rho * phi**2, 2 * dr * phi
            else:
                along_e, along_perp = -3 * dr * phi**2, -rho * phi**3
            vn = dn if k == 1 else 0.0
            out.append(self._place(idx, along_e * c - along_perp * s, along_e * s + along_perp * c, vn))
        return out

    def evaluate(self, idx: np.ndarray, s_mm: np.ndarray, order: int) -> list[np.ndarray]:
        """[pos, T, K, Q][:order + 1] at local arc length ``s_mm`` of arcs ``idx``."""
        tab = self._rows(idx)
        d = self._derivatives(idx, tab, self._u_of_s(tab, s_mm), order)
        return [d[0]] + s_derivatives(d, order)

    def extreme_parameters(self) -> tuple[np.ndarray, np.ndarray]:
        """(arc index (P,), u (P,)) where arcs reach an axis-parallel extreme in their plane, plus their ends."""
        m = len(self.length_mm)
        idx = np.repeat(np.arange(m), 4)
        angle = np.tile(np.arange(4) * (math.pi / 2), m)
        phi = self.sweep[idx]
        ahead = np.where(phi > 0, angle - self.theta0[idx], self.theta0[idx] - angle) % TWO_PI
        u = ahead / np.abs(phi)
        keep = u <= 1.0
        return (np.concatenate([idx[keep], np.arange(m), np.arange(m)]),
                np.concatenate([u[keep], np.zeros(m), np.ones(m)]))
