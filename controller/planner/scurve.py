"""Closed-form speed changes along s: jerk-limited (S-curve) and acceleration-limited (trapezoid).

A speed change from v0 to v1 that starts and ends with zero acceleration, with |s̈| <= a and
|s⃛| <= j, takes the time

    T(Δv) = 2·sqrt(Δv/j)     if Δv <= a²/j   (the acceleration limit is not reached)
    T(Δv) = Δv/a + a/j       otherwise,

and, because its speed profile is point-symmetric about its middle, covers the distance
D = (v0 + v1)/2 · T.  The inverse — the largest speed change possible over a distance d — is a
depressed cubic in sqrt(Δv) (first case) or a quadratic in Δv (second case).  Every function is
vectorised over numpy arrays and works on speeds in mm/s, distances in mm.
"""

from __future__ import annotations

import numpy as np


def scurve_time_s(dv_mm_s, a_mm_s2, j_mm_s3) -> np.ndarray:
    """Duration of a jerk-limited speed change of |dv| with zero acceleration at both ends, s."""
    dv = np.abs(np.asarray(dv_mm_s, dtype=float))
    a = np.asarray(a_mm_s2, dtype=float)
    j = np.asarray(j_mm_s3, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(dv * j <= a * a, 2.0 * np.sqrt(dv / j), dv / a + a / j)


def scurve_distance_mm(v0_mm_s, v1_mm_s, a_mm_s2, j_mm_s3) -> np.ndarray:
    """Distance of the time-optimal jerk-limited change from v0 to v1 (a = 0 at both ends), mm."""
    v0 = np.asarray(v0_mm_s, dtype=float)
    v1 = np.asarray(v1_mm_s, dtype=float)
    return 0.5 * (v0 + v1) * scurve_time_s(v1 - v0, a_mm_s2, j_mm_s3)


def _depressed_cubic_root(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The real root x >= 0 of x³ + p·x = q for p >= 0, q >= 0 (stable Cardano form)."""
    sqrt_delta = np.sqrt(0.25 * q * q + (p / 3.0) ** 3)
    u = np.cbrt(0.5 * q + sqrt_delta)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(u > 0.0, p / (3.0 * u), 0.0)
        x = q / (u * u + u * w + w * w)
    return np.where(q > 0.0, x, 0.0)


def scurve_reachable_speed_mm_s(v_end_mm_s, d_mm, a_mm_s2, j_mm_s3) -> np.ndarray:
    """Largest v >= v_end such that the S-curve change between v and v_end fits in d, mm/s.

    The change is symmetric (accelerating from v_end or braking to v_end take the same
    distance), so this serves both the forward and the backward pass.  With v_end = 0 it is
    the exact rest-to-rest braking speed from (v, a = 0) over the distance d.
    """
    v_end = np.asarray(v_end_mm_s, dtype=float)
    d = np.maximum(np.asarray(d_mm, dtype=float), 0.0)
    a = np.asarray(a_mm_s2, dtype=float)
    j = np.asarray(j_mm_s3, dtype=float)
    dv_star = a * a / j
    d_star = (2.0 * v_end + dv_star) * (a / j)
    if d_star.ndim == 1 and d.ndim == 1 and d_star.size >= 256:
        if v_end.ndim == 0 and v_end == 0.0 and _plain(a) and _plain(j):
            return _reachable_from_rest(d, a, j, d <= d_star)
        return _reachable_split(v_end, d, a, j, d <= d_star)
    # Case 1: x = sqrt(Δv), d·sqrt(j) = x³ + 2·v_end·x.
    x = _depressed_cubic_root(2.0 * v_end * np.ones_like(d), d * np.sqrt(j))
    dv_short = x * x
    # Case 2: Δv²/(2a) + Δv·(v_end/a + a/(2j)) + (v_end·a/j - d) = 0, stable root.
    b = v_end / a + 0.5 * a / j
    c = v_end * a / j - d
    disc = np.sqrt(np.maximum(b * b - 2.0 * c / a, 0.0))
    dv_long = np.maximum(-2.0 * c, 0.0) / (b + disc)
    return v_end + np.where(d <= d_star, dv_short, dv_long)


def _reachable_split(v_end, d, a, j, short) -> np.ndarray:
    """``scurve_reachable_speed_mm_s`` for 1-D arrays, each case evaluated only where it applies
    (the same expressions element by element, so the same numbers)."""
    v_end, a, j = (np.broadcast_to(x, d.shape) for x in (v_end, a, j))
    out = np.empty(d.shape)
    i = np.flatnonzero(short)
    ve = v_end[i]
    x = _depressed_cubic_root(2.0 * ve, d[i] * np.sqrt(j[i]))
    out[i] = ve + x * x
    i = np.flatnonzero(~short)
    ve, dl, al, jl = v_end[i], d[i], a[i], j[i]
    b = ve / al + 0.5 * al / jl
    c = ve * al / jl - dl
    disc = np.sqrt(np.maximum(b * b - 2.0 * c / al, 0.0))
    out[i] = ve + np.maximum(-2.0 * c, 0.0) / (b + disc)
    return out


def _plain(x: np.ndarray) -> bool:
    """True if every element is positive and finite (no 0·x, 0/x or x/x surprises)."""
    return bool(np.all((x > 0.0) & (x < np.inf)))


def _reachable_from_rest(d, a, j, short) -> np.ndarray:
    """``_reachable_split`` for v_end = +0.0 with a, j positive and finite: the terms with
    v_end drop out exactly (0·x = 0/x = +0.0 and y + 0.0 = y for y >= 0), so these are the same
    numbers without them (the look-ahead cap brakes to rest at every sample)."""
    a, j = (np.broadcast_to(x, d.shape) for x in (a, j))
    out = np.empty(d.shape)
    i = np.flatnonzero(short)
    q = d[i] * np.sqrt(j[i])
    # _depressed_cubic_root(0, q): sqrt(q²/4 + 0), w = 0, x = q / (u² + u·0 + 0)
    u = np.cbrt(0.5 * q + np.sqrt(0.25 * q * q))
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(q > 0.0, q / (u * u), 0.0)
    x[~np.isfinite(u)] = np.nan  # the general form's u·0 is NaN for an infinite u (q = inf)
    out[i] = x * x
    i = np.flatnonzero(~short)
    dl, al, jl = d[i], a[i], j[i]
    b = 0.5 * al / jl  # v_end / a + 0.5 a / j
    c = -dl  # v_end a / j - d
    disc = np.sqrt(np.maximum(b * b - 2.0 * c / al, 0.0))
    out[i] = np.maximum(-2.0 * c, 0.0) / (b + disc)
    return out


def trapezoid_distance_mm(v0_mm_s, v1_mm_s, a_mm_s2) -> np.ndarray:
    """Distance of an acceleration-limited speed change from v0 to v1, mm."""
    v0 = np.asarray(v0_mm_s, dtype=float)
    v1 = np.asarray(v1_mm_s, dtype=float)
    return np.abs(v1 * v1 - v0 * v0) / (2.0 * np.asarray(a_mm_s2, dtype=float))


def trapezoid_reachable_speed_mm_s(v_end_mm_s, d_mm, a_mm_s2) -> np.ndarray:
    """Largest v >= v_end such that an acceleration-limited change to v_end fits in d, mm/s."""
    v_end = np.asarray(v_end_mm_s, dtype=float)
    d = np.maximum(np.asarray(d_mm, dtype=float), 0.0)
    return np.sqrt(v_end * v_end + 2.0 * np.asarray(a_mm_s2, dtype=float) * d)


def scurve_rest_to_rest_time_s(length_mm, v_mm_s, a_mm_s2, j_mm_s3) -> float:
    """Time-optimal jerk-limited rest-to-rest time over a length (cruise capped at v), s.

    The textbook reference used by the tests: T = L/v + v/a + a/j when both v and a are
    reached; shorter moves use the largest peak speed that fits.
    """
    length, v, a, j = float(length_mm), float(v_mm_s), float(a_mm_s2), float(j_mm_s3)
    d_full = 2.0 * float(scurve_distance_mm(0.0, v, a, j))
    if d_full <= length:
        return (length - d_full) / v + 2.0 * float(scurve_time_s(v, a, j))
    v_peak = float(scurve_reachable_speed_mm_s(0.0, 0.5 * length, a, j))
    return 2.0 * float(scurve_time_s(v_peak, a, j))
