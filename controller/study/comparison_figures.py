"""Figures of a comparison: :class:`~controller.study.comparison.Comparison` -> ``matplotlib`` Figures.

``vcnc compare --out DIR`` saves them as ``DIR/<name>.png`` and embeds them in the report:

- ``paths``: every program's controller path and the CAM points, in the plane that shows the
  worst Er zone, with zooms on the three worst Er zones of the least accurate program;
- ``er_along_path``: Er of every program along the path (the critical zones marked, numbered as
  in ``critical_zones``, on the first program's s);
- ``feed_<program>``: the feed along the path, coloured by the limit that binds;
- ``critical_zones``: the largest Er of every program in each critical zone.  The zones are the
  worst Er zones of **each** program (:data:`ZONES_PER_PROGRAM`), mapped to the common reference
  (the CAM parameter, ``ErrorProfile.ref_s_mm``) and merged where they overlap, so they are the
  places where any program is inaccurate, whichever program is the baseline (the linear program's
  own worst zones are knees everywhere, meaningless alone); ranked by their largest Er.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from dataclasses import dataclass

from controller.analysis import Zone
from controller.analysis.tables import RELATIVE_FLOOR
from controller.analysis.plots import error_figure, feed_figure, paths_figure, zone_bars_figure, zoom_boxes
from controller.planner import LimitReason
from controller.study.comparison import Comparison, RunDigest


#: Worst Er zones taken from each program for ``critical_zones`` (a display choice: how many
#: places per program the figure shows), and the most zones drawn after merging.
ZONES_PER_PROGRAM = 3
MAX_CRITICAL_ZONES = 8


@dataclass(frozen=True)
class CriticalZone:
    """A zone on the common reference where some program's Er is among its worst.

    ``ref_lo_mm``–``ref_hi_mm``: the CAM-parameter range; ``lines``: (first, last) NC line of the
    programs' zones in it; ``found_in``: the programs it is a worst zone of; ``er_mm``: the largest
    Er of every program in the range (0 where a program has no sample there), in ``runs`` order.
    """

    ref_lo_mm: float
    ref_hi_mm: float
    lines: tuple[int, int]
    found_in: tuple[str, ...]
    er_mm: tuple[float, ...]


def critical_zones(runs, per_program: int = ZONES_PER_PROGRAM,
                   max_zones: int = MAX_CRITICAL_ZONES) -> list[CriticalZone]:
    """The worst Er zones of each run, on the common reference, merged where they overlap, with
    the largest Er of every run in each; ranked by that largest Er (largest first).  A run's zone
    whose peak is numerically zero (below ``RELATIVE_FLOOR`` of the largest zone peak of all
    runs, e.g. the linear program's own, ~1e-14 mm) is left out before merging."""
    found = []  # (lo, hi, line lo, line hi, name)
    for run in runs:
        for zone in run.er.stats(n_zones=per_program).worst_zones:
            inside = (run.er.s_mm >= zone.s_start_mm) & (run.er.s_mm <= zone.s_end_mm)
            if inside.any():
                ref = run.er.ref_s_mm[inside]
                lines = zone.lines or (0,)
                found.append((float(ref.min()), float(ref.max()), min(lines), max(lines), run.name,
                              float(zone.value_mm)))
    # a zone whose peak is numerically zero (the CAM program's own "worst zones", Er ~1e-14 mm,
    # may span the whole path) would swallow the others when merged: left out first
    top = max((f[5] for f in found), default=0.0)
    found = sorted(f[:5] for f in found if f[5] > RELATIVE_FLOOR * top)
    merged: list[list] = []
    for lo, hi, a, b, name in found:  # overlapping ranges -> one zone
        if merged and lo <= merged[-1][1]:
            last = merged[-1]
            last[1], last[2], last[3] = max(last[1], hi), min(last[2], a), max(last[3], b)
            if name not in last[4]:
                last[4].append(name)
        else:
            merged.append([lo, hi, a, b, [name]])
    zones = []
    for lo, hi, a, b, names in merged:
        er = []
        for run in runs:
            sel = (run.er.ref_s_mm >= lo) & (run.er.ref_s_mm <= hi)
            er.append(float(run.er.error_mm[sel].max()) if sel.any() else 0.0)
        zones.append(CriticalZone(lo, hi, (a, b), tuple(names), tuple(er)))
    zones.sort(key=lambda z: -max(z.er_mm))
    return zones[:max_zones]


def _on_run_s(run, zone: CriticalZone) -> Zone | None:
    """A critical zone as a Zone on one run's own s (for marking it along the path)."""
    sel = (run.er.ref_s_mm >= zone.ref_lo_mm) & (run.er.ref_s_mm <= zone.ref_hi_mm)
    if not sel.any():
        return None
    s = run.er.s_mm[sel]
    # marked at the zone's largest Er of any program (the run's own may be 0: the CAM program)
    return Zone(float(s.min()), float(s.max()), zone.lines, max(zone.er_mm), 0.5 * float(s.min() + s.max()))


def figures(cmp: Comparison) -> dict[str, Figure]:
    """The comparison figures, ``{file stem: Figure}``: paths with zooms on the worst zones, Er
    along the path, feed along the path per program, and the largest Er of every program in the
    critical zones (:func:`critical_zones`)."""
    base = cmp.runs[0]
    worst = max(cmp.runs, key=lambda r: float(np.max(r.er.error_mm, initial=0.0)))
    crit = critical_zones(cmp.runs)
    marks = [z for z in (_on_run_s(base, c) for c in crit) if z is not None]
    out: dict[str, Figure] = {}
    worst_zones = worst.er.stats(n_zones=3).worst_zones
    plane = _view_plane(worst, worst_zones[0]) if worst_zones else "xy"
    boxes = zoom_boxes(worst.er.s_mm, _er_positions(worst), worst_zones, plane=plane) if worst_zones else []
    out["paths"] = paths_figure([(r.name, r.path_pos_mm) for r in cmp.runs], zoom_boxes_mm=boxes, plane=plane,
                                reference_mm=cmp.cam_mm,
                                title=f"controller paths and CAM points ({plane.upper()}; zooms: worst Er zones "
                                      f"of {worst.name})")
    out["er_along_path"] = error_figure([(r.name, r.er) for r in cmp.runs], zones=marks,
                                        title=f"Er along the path (reference: {cmp.reference})\nshaded: the critical "
                                              f"zones, numbered as in critical_zones, on {base.name}'s s")
    names = {int(r): r.name.lower() for r in LimitReason}
    for r in cmp.runs:
        s, feed, prog, binding = r.feed
        out[f"feed_{r.name}"] = feed_figure(s, feed, prog, binding, names, title=f"{r.name}: feed along the path",
                                            every_cycle=False)
    if len(cmp.runs) > 1 and crit:
        number = {r.name: f"#{i + 1}" for i, r in enumerate(cmp.runs)}  # names can be long paths
        labels = [f"zone {k + 1}\nCAM s {z.ref_lo_mm:.1f}–{z.ref_hi_mm:.1f} mm\nlines {z.lines[0]}–{z.lines[1]}\n"
                  f"worst of {', '.join(number[n] for n in z.found_in)}" for k, z in enumerate(crit)]
        series = [(f"#{i + 1} {r.name}", [z.er_mm[i] for z in crit]) for i, r in enumerate(cmp.runs)]
        out["critical_zones"] = zone_bars_figure(
            labels, series, title=f"Er in the critical zones (reference: {cmp.reference})",
            note=f"zones: the {ZONES_PER_PROGRAM} worst Er zones of each program, merged on the reference "
                 f"(CAM parameter), those with an Er > 0; zone 1 has the largest Er")
    return out


def _view_plane(run: RunDigest, zone) -> str:
    """The plane that shows a zone's error: the path direction and the error direction there."""
    k = int(np.argmax(np.where((run.er.s_mm >= zone.s_start_mm) & (run.er.s_mm <= zone.s_end_mm),
                               run.er.error_mm, -1.0)))
    s_peak = run.er.s_mm[k]
    i = min(int(np.searchsorted(run.path_s_mm, s_peak)), run.path_s_mm.size - 2)
    tangent = np.abs(run.path_pos_mm[i + 1] - run.path_pos_mm[i])
    along = int(np.argmax(tangent))
    # the error is normal to the path: of the two other axes, the one the path curves in most
    window = (run.path_s_mm > s_peak - 2.0) & (run.path_s_mm < s_peak + 2.0)
    spread = np.ptp(run.path_pos_mm[window], axis=0) if window.sum() > 1 else np.ones(3)
    spread[along] = -1.0
    other = int(np.argmax(spread))
    return "".join("xyz"[a] for a in sorted((along, other)))


def _er_positions(run: RunDigest) -> np.ndarray:
    return np.column_stack([np.interp(run.er.s_mm, run.path_s_mm, run.path_pos_mm[:, i]) for i in range(3)])
