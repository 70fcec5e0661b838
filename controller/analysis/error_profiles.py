"""Analysis: geometric error measures (Er, E, contour, following, total) -> ``ErrorProfile``, ``ErrorStats``.

Every measure is first an :class:`ErrorProfile` (error samples along a path parameter s, with
their NC lines), then summarised by :meth:`ErrorProfile.stats` into a frozen :class:`ErrorStats`
(max, RMS, 95th percentile, worst zones).  Distances come from :mod:`controller.nearest`
(segment-exact on polylines, Newton-refined on smooth curves).

Global and local distances: :func:`deviation_profile` and :func:`total_error` take the distance
to the whole reference (a k-d tree search); the measures of a run (:func:`contour_error`,
:func:`local_deviation`, the run's total error in :func:`controller.analysis.measure.measure_run`)
and ``E`` (:func:`compensation_change`) take the **local** one
(:func:`controller.nearest.project_local`): the nearest point within ± 3 R of arc length of the
query's own place on the reference, R its distance to the reference point there.  The two are
equal unless the reference comes back near the query by another pass (a retrace, a plunge and
its retract, the next turn of a circle), where the local one measures against the query's own
pass and its cost does not grow with the number of passes.

Definitions
-----------
``Er``, interpolation error (the paper's Fig. 2a): deviation between the CAM polyline (the
programmed points) and the curve the controller makes of them, ``deviation_profile(path,
cam.as_polyline())`` (the run's Er; :func:`controller.path.error.interpolation_error` gives the
path stage's refined maxima and zones from the same engine).  It is taken **both ways**:

- each sample of the controller path → the CAM polyline (a CSPLINE rippling between its points,
  the paper's Eq. 9), and
- each CAM point → the controller path (a BSPLINE cutting a corner: the paper's Eq. 1 measures
  |P1 Q|, from the control point to the curve, which the path → polyline distance misses: at a
  90° corner it sees only ε·sin 45°).

The profile merges both sets of samples along the controller path's s (a CAM point is placed at
its foot on the path), so its max is the symmetric (Hausdorff) distance of the two curves.

``E``, compensation change (Fig. 2b): the same two-way (local) deviation between the original
controller path and the compensated one, along the original path's s (so its zones sit where the Er zones of
the original program are).

Contour error of the drives: (local) distance of each actual position to the commanded path,
along the commanded s of the same IPO cycle.  Not the time-aligned difference: a lag along the path is not
a contour error.  **Following error**: cmd − act at the same time, per axis (max |·| and RMS).

Total error: distance of each actual tool position to the CAM polyline (two-way as for Er), i.e.
interpolation, compensation and servo errors together, as a measuring machine would see them.

Statistics are over samples: for IPO-cycle samples that is time-weighted, for a path sampled at
a constant step it is length-weighted; pass ``weights`` to choose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.analysis._arrays import lines_near, readonly, runs, weighted_percentile
from controller.nearest import Curve, PolylineIndex, Projection, project, project_local, segment_guess

DEFAULT_N_ZONES = 5
DEFAULT_MERGE_GAP_MM = 0.1
DEFAULT_MAX_LINES = 20


@dataclass(frozen=True, slots=True)
class Zone:
    """A stretch of the path where a measure is high (an error zone or a slow zone).

    Attributes
    ----------
    s_start_mm, s_end_mm : float
        Extent along the path parameter, mm.
    lines : tuple of int
        NC lines in the zone, ascending (at most ``max_lines``: then those nearest the peak).
    value_mm : float
        The zone's peak value, mm.
    s_peak_mm : float
        Where the peak is, mm (NaN if unknown).
    """

    s_start_mm: float
    s_end_mm: float
    lines: tuple[int, ...]
    value_mm: float
    s_peak_mm: float = float("nan")


@dataclass(frozen=True, slots=True)
class ErrorStats:
    """Summary of an error profile (all in mm).

    Attributes
    ----------
    max_mm, rms_mm, p95_mm : float
        Largest error, root mean square and 95th percentile over the samples (weighted if
        weights were given).
    worst_zones : tuple of Zone
        Separated zones above the zone threshold, largest peak first.
    """

    max_mm: float
    rms_mm: float
    p95_mm: float
    worst_zones: tuple[Zone, ...]


@dataclass(frozen=True, slots=True, eq=False)
class ErrorProfile:
    """Error samples along a path parameter (sorted by s).

    Attributes
    ----------
    s_mm : ndarray, shape (N,)
        Non-decreasing path parameter of the samples, mm.
    error_mm : ndarray, shape (N,)
        Error (a distance, >= 0), mm.
    line : ndarray of int, shape (N,)
        NC line at each sample.
    ref_s_mm : ndarray, shape (N,)
        Parameter of the matching point on the reference curve, mm (lets two profiles against
        the same reference be compared zone by zone, see :func:`zone_comparison`).
    """

    s_mm: np.ndarray
    error_mm: np.ndarray
    line: np.ndarray
    ref_s_mm: np.ndarray

    def __post_init__(self) -> None:
        n = np.shape(self.s_mm)[0] if np.ndim(self.s_mm) else -1
        for name, dtype in (("s_mm", float), ("error_mm", float), ("line", np.int64), ("ref_s_mm", float)):
            value = np.array(getattr(self, name), dtype=dtype).reshape(-1)
            if value.size != n:
                raise ValueError(f"ErrorProfile.{name}: expected {n} samples, got {value.size}")
            object.__setattr__(self, name, readonly(value))

    def stats(self, *, weights: np.ndarray | None = None, threshold_mm: float | None = None,
              n_zones: int = DEFAULT_N_ZONES, merge_gap_mm: float = DEFAULT_MERGE_GAP_MM,
              max_lines: int = DEFAULT_MAX_LINES) -> ErrorStats:
        """Summary statistics; see :func:`error_stats`."""
        return error_stats(self.error_mm, self.s_mm, self.line, weights=weights,
                           threshold_mm=threshold_mm, n_zones=n_zones, merge_gap_mm=merge_gap_mm,
                           max_lines=max_lines)


def find_zones(value: np.ndarray, s_mm: np.ndarray, line: np.ndarray, threshold: float, *,
               n_zones: int = DEFAULT_N_ZONES, merge_gap_mm: float = DEFAULT_MERGE_GAP_MM,
               max_lines: int = DEFAULT_MAX_LINES) -> tuple[Zone, ...]:
    """Separated high zones of a sampled quantity along s.

    Contiguous samples with ``value >= threshold`` (and > 0) form runs; runs closer than
    ``merge_gap_mm`` in s are merged into one zone; zones are ranked by their peak.

    Parameters
    ----------
    value : ndarray, shape (N,)
        The quantity (any unit; ``Zone.value_mm`` carries it).
    s_mm : ndarray, shape (N,)
        Non-decreasing path parameter, mm.
    line : ndarray of int, shape (N,)
        NC line per sample.
    threshold : float
        Zone threshold, same unit as ``value``.
    n_zones : int
        Number of zones returned (largest peaks first).
    merge_gap_mm : float
        Runs separated by less than this (in s) are one zone.
    max_lines : int
        Largest number of NC lines listed per zone.

    Returns
    -------
    tuple of Zone
    """
    value = np.asarray(value, dtype=float)
    s_mm = np.asarray(s_mm, dtype=float)
    start, stop = runs((value >= threshold) & (value > 0.0))
    if start.size == 0 or n_zones <= 0:
        return ()
    gap = s_mm[start[1:]] - s_mm[stop[:-1] - 1]
    new_zone = np.concatenate([[True], gap >= merge_gap_mm])
    first_run = np.flatnonzero(new_zone)
    z_start = start[first_run]
    z_stop = stop[np.append(first_run[1:] - 1, start.size - 1)]
    # samples between merged runs are below the threshold, so reduceat's max is the zone's peak
    peak = np.maximum.reduceat(value, z_start)
    top = np.argsort(-peak, kind="stable")[:n_zones]
    zones = []
    for z in top:  # one iteration per reported zone, not per sample
        a, b = int(z_start[z]), int(z_stop[z])
        i_peak = a + int(np.argmax(value[a:b]))
        zones.append(Zone(float(s_mm[a]), float(s_mm[b - 1]),
                          lines_near(line[a:b], s_mm[a:b], s_mm[i_peak], max_lines),
                          float(peak[z]), float(s_mm[i_peak])))
    return tuple(zones)


def error_stats(error_mm: np.ndarray, s_mm: np.ndarray, line: np.ndarray, *,
                weights: np.ndarray | None = None, threshold_mm: float | None = None,
                n_zones: int = DEFAULT_N_ZONES, merge_gap_mm: float = DEFAULT_MERGE_GAP_MM,
                max_lines: int = DEFAULT_MAX_LINES) -> ErrorStats:
    """Max, RMS, 95th percentile and worst zones of an error profile.

    Parameters
    ----------
    error_mm : ndarray, shape (N,)
        Error samples, mm.
    s_mm : ndarray, shape (N,)
        Non-decreasing path parameter of the samples, mm.
    line : ndarray of int, shape (N,)
        NC line per sample.
    weights : ndarray, shape (N,), optional
        Sample weights (e.g. ds or dt) for RMS and percentile; default: equal.
    threshold_mm : float, optional
        Zone threshold; default: the 95th percentile (zones = the worst 5 % of the samples).
    n_zones, merge_gap_mm, max_lines
        See :func:`find_zones`.

    Returns
    -------
    ErrorStats
        All NaN with no zones for an empty profile.
    """
    e = np.asarray(error_mm, dtype=float)
    if e.size == 0:
        nan = float("nan")
        return ErrorStats(nan, nan, nan, ())
    if weights is None:
        rms = float(np.sqrt(np.mean(e * e)))
    else:
        w = np.asarray(weights, dtype=float)
        rms = float(np.sqrt(np.sum(w * e * e) / np.sum(w))) if np.sum(w) > 0 else float("nan")
    p95 = weighted_percentile(e, weights, 95.0)
    threshold = p95 if threshold_mm is None else float(threshold_mm)
    zones = find_zones(e, s_mm, line, threshold, n_zones=n_zones, merge_gap_mm=merge_gap_mm,
                       max_lines=max_lines)
    return ErrorStats(float(e.max()), rms, p95, zones)


# --- the measures ----------------------------------------------------------------------------

def merge_profiles(parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]) -> ErrorProfile:
    """One profile, sorted by s (stable), of parts ``(s_mm (n,), error_mm (n,), line (n,),
    ref_s_mm (n,))`` (the fields of :class:`ErrorProfile`)."""
    s, e, line, ref = (np.concatenate([np.asarray(a, dtype=t) for a in x])
                       for x, t in zip(zip(*parts), (float, float, np.int64, float)))
    order = np.argsort(s, kind="stable")
    return ErrorProfile(s.take(order), e.take(order), line.take(order), ref.take(order))


def deviation_profile(curve: Curve, reference: Curve, *, two_sided: bool = True,
                      curve_index: PolylineIndex | None = None,
                      reference_index: PolylineIndex | None = None) -> ErrorProfile:
    """Deviation of ``curve`` from ``reference`` along ``curve``'s s (see the module docstring).

    Parameters
    ----------
    curve : Curve
        The curve whose deviation is measured; the profile follows its s and NC lines.
    reference : Curve
        The reference (polyline, or smooth if it has ``evaluate``).
    two_sided : bool
        Also measure every reference vertex against ``curve`` (placed at its foot on ``curve``);
        then the profile's max is the Hausdorff distance.
    curve_index, reference_index : PolylineIndex, optional
        Prebuilt indices of the two curves (to reuse them).

    Returns
    -------
    ErrorProfile
    """
    return deviation_and_feet(curve, reference, two_sided=two_sided, curve_index=curve_index,
                              reference_index=reference_index)[0]


def deviation_and_feet(curve: Curve, reference: Curve, *, two_sided: bool = True,
                       curve_index: PolylineIndex | None = None,
                       reference_index: PolylineIndex | None = None) -> tuple[ErrorProfile, Projection | None]:
    """:func:`deviation_profile` (same arguments) and the projection of the reference vertices
    (M,) on ``curve`` (None if not ``two_sided``).

    Two-sided, the reference vertices are projected first: where they land on ``curve`` tells
    each curve vertex which reference segment to start from (a guess only: the search is exact).
    """
    back = guess = None
    if two_sided:
        back = project(reference.pos_mm, curve_index or curve)
        guess = segment_guess(back.s_mm, curve.s_mm)
    fwd = project(curve.pos_mm, reference_index or reference, segment_guess=guess)
    parts = [(curve.s_mm, fwd.distance_mm, curve.vertex_line, fwd.s_mm)]
    if two_sided:
        parts.append((back.s_mm, back.distance_mm, back.line, reference.s_mm))
    return merge_profiles(parts), back


def local_deviation(curve: Curve, reference: Curve, reference_s_on_curve_mm: np.ndarray) -> tuple[ErrorProfile, Projection]:
    """Two-way deviation of ``curve`` from ``reference`` by local nearest points (the run's Er).

    As :func:`deviation_and_feet` (two-sided), but every distance is the *local* one of
    :func:`controller.nearest.project_local`: the nearest point among the segments near the
    query's home, within W = 3 R of arc length, R being the query's distance to its home point.
    The homes come from ``reference_s_on_curve_mm`` (M,), mm: where ``curve`` passes each
    reference vertex (for the CAM polyline on the controller path: the path s at the end of the
    vertex's block).  A reference vertex k is searched on ``curve`` around that s; a curve vertex
    at s around the reference parameter of s, linear between the reference vertices' homes (made
    non-decreasing).  On a curve that does not come back near itself this is the global deviation
    (the window holds the global foot, :mod:`controller.nearest.local`); where the curve retraces
    itself, each sample is measured against its own pass.

    Returns
    -------
    (ErrorProfile, Projection)
        The profile along ``curve``'s s (reference vertices placed at their feet), and the
        projection of the reference vertices (M,) on ``curve``.
    """
    home = np.maximum.accumulate(np.asarray(reference_s_on_curve_mm, dtype=float).reshape(-1))
    if home.size != reference.s_mm.size:
        raise ValueError(f"local_deviation: reference_s_on_curve_mm must have M = {reference.s_mm.size} "
                         f"entries, got {home.size}")
    back = project_local(reference.pos_mm, curve, home)
    fwd = project_local(curve.pos_mm, reference, np.interp(curve.s_mm, home, reference.s_mm))
    return merge_profiles([(curve.s_mm, fwd.distance_mm, curve.vertex_line, fwd.s_mm),
                           (back.s_mm, back.distance_mm, back.line, reference.s_mm)]), back


def compensation_change(original: Curve, compensated: Curve) -> ErrorProfile:
    """``E``: original controller path vs the compensated one, two-way, along the original's s, by
    local nearest points (:func:`local_deviation`).

    The homes are proportional arc length: a vertex at s on one path is searched on the other
    around s · L_other / L_own (the compensated path is the original moved by microns, so the
    two arc lengths run together).  Where the homes drift apart, R (the distance to the home
    point) grows with the drift and the window (3 R) with it.  Two paths that do not come back
    near themselves give the global two-way deviation; retraced ones are compared pass by pass,
    in time proportional to their samples.
    """
    scale = (original.s_mm[-1] - original.s_mm[0]) / max(compensated.s_mm[-1] - compensated.s_mm[0], 1e-300)
    home = original.s_mm[0] + (compensated.s_mm - compensated.s_mm[0]) * scale
    return local_deviation(original, compensated, home)[0]


def contour_error(act_mm: np.ndarray, commanded: Curve, s_cmd_mm: np.ndarray, line: np.ndarray, *,
                  window_mm: float | None = None,
                  commanded_index: PolylineIndex | None = None) -> ErrorProfile:
    """Contour error: distance of each actual position to the commanded path, near its own place.

    Parameters
    ----------
    act_mm : ndarray, shape (N, 3)
        Actual positions per IPO cycle, mm.
    commanded : Curve
        The commanded path: the set-point polyline (``Curve.from_samples(s_mm, pos_mm, line)``)
        or the controller path (with ``evaluate``).
    s_cmd_mm : ndarray, shape (N,)
        Commanded path parameter at each cycle, mm (the profile's s and each point's home).
    line : ndarray of int, shape (N,)
        NC line at each cycle.
    window_mm : float, optional
        Search within ± this of the commanded s.  Default: the local nearest point
        (:func:`controller.nearest.project_local`): within ± 3 R, R = the distance of the actual
        position to the commanded path's point at its commanded s (the following error when the
        set-point lies on the path).  That window holds the global nearest point unless the path
        comes back near the tool by another pass (a retrace), which is not the same place.
    commanded_index : PolylineIndex, optional
        Prebuilt index of ``commanded`` (accepted for reuse; the windowed searches need none).
    """
    s_cmd = np.asarray(s_cmd_mm, dtype=float)
    reference = commanded_index or commanded
    if window_mm is None:
        proj = project_local(act_mm, reference, s_cmd)
    else:
        proj = project(act_mm, reference, s_hint_mm=s_cmd, window_mm=window_mm)
    return ErrorProfile(s_cmd, proj.distance_mm, line, proj.s_mm)


def total_error(act_mm: np.ndarray, s_cmd_mm: np.ndarray, line: np.ndarray, cam: Curve, *,
                two_sided: bool = True) -> ErrorProfile:
    """Total error: actual tool positions vs the CAM polyline, along the commanded s.

    Parameters
    ----------
    act_mm : ndarray, shape (N, 3)
        Actual positions per IPO cycle, mm.
    s_cmd_mm : ndarray, shape (N,)
        Commanded path parameter at each cycle (labels the actual polyline), mm.
    line : ndarray of int, shape (N,)
        NC line at each cycle.
    cam : Curve
        The CAM polyline.
    two_sided : bool
        Also measure the CAM points against the actual polyline (corner cutting by the servo).
    """
    actual = Curve.from_samples(s_cmd_mm, act_mm, line)
    return deviation_profile(actual, cam.as_polyline(), two_sided=two_sided)


@dataclass(frozen=True, slots=True)
class FollowingError:
    """Following error cmd − act at the same IPO cycle.

    Attributes
    ----------
    max_abs_mm : tuple of 3 float
        Largest |cmd − act| per axis (X, Y, Z), mm.
    rms_mm : tuple of 3 float
        RMS per axis, mm.
    max_norm_mm : float
        Largest Euclidean |cmd − act|, mm.
    line_of_max : tuple of 3 int
        NC line where each axis has its largest error.
    """

    max_abs_mm: tuple[float, float, float]
    rms_mm: tuple[float, float, float]
    max_norm_mm: float
    line_of_max: tuple[int, int, int]


def following_error(cmd_mm: np.ndarray, act_mm: np.ndarray, line: np.ndarray) -> FollowingError:
    """Following error per axis (time-aligned), see :class:`FollowingError`.

    Parameters
    ----------
    cmd_mm, act_mm : ndarray, shape (N, 3)
        Commanded and actual positions at the same IPO cycles, mm.
    line : ndarray of int, shape (N,)
        NC line per cycle.
    """
    diff = np.asarray(cmd_mm, dtype=float) - np.asarray(act_mm, dtype=float)
    if diff.ndim != 2 or diff.shape[1] != 3 or diff.shape[0] == 0:
        raise ValueError(f"following_error: need (N, 3) arrays with N > 0, got {diff.shape}")
    line = np.asarray(line)
    peak, rms, i_max = [], [], []
    for x in np.ascontiguousarray(diff.T):
        absd = np.abs(x)
        i = int(np.argmax(absd))
        peak.append(float(absd[i]))
        i_max.append(i)
        rms.append(float(np.sqrt(np.mean(x * x))))
    return FollowingError(tuple(peak), tuple(rms), float(np.sqrt(np.max(np.einsum("ij,ij->i", diff, diff)))),
                          tuple(int(line[i]) for i in i_max))


@dataclass(frozen=True, slots=True)
class ZoneComparison:
    """One critical zone before and after compensation (the bars of the paper's Fig. 9).

    Attributes
    ----------
    label : str
        "zone 1", ... in the order of the ``before`` zones.
    lines : tuple of int
        NC lines of the zone in the ``before`` program.
    ref_s_start_mm, ref_s_end_mm : float
        The zone's extent on the common reference (the CAM polyline), mm.
    before_mm, after_mm : float
        Largest error in the zone before and after, mm.
    """

    label: str
    lines: tuple[int, ...]
    ref_s_start_mm: float
    ref_s_end_mm: float
    before_mm: float
    after_mm: float


def zone_comparison(before: ErrorProfile, after: ErrorProfile, zones: tuple[Zone, ...], *,
                    margin_mm: float = 0.0) -> tuple[ZoneComparison, ...]:
    """Largest error of ``after`` in each zone of ``before``, matched on the common reference.

    Both profiles must measure against the same reference (e.g. Er of the original and of the
    compensated program, both against the CAM polyline): a zone found on ``before``'s s is
    mapped to the reference parameter range of its samples (± ``margin_mm``), and ``after``'s
    samples whose ``ref_s_mm`` falls in that range give the after value (0 if none).
    """
    out = []
    for k, zone in enumerate(zones):  # one iteration per zone
        inside = (before.s_mm >= zone.s_start_mm) & (before.s_mm <= zone.s_end_mm)
        if not inside.any():
            continue
        ref = before.ref_s_mm[inside]
        lo, hi = float(ref.min()) - margin_mm, float(ref.max()) + margin_mm
        sel = (after.ref_s_mm >= lo) & (after.ref_s_mm <= hi)
        after_mm = float(after.error_mm[sel].max()) if sel.any() else 0.0
        out.append(ZoneComparison(f"zone {k + 1}", zone.lines, lo, hi,
                                  float(before.error_mm[inside].max()), after_mm))
    return tuple(out)
