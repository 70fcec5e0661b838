"""The paper study: test piece -> compensated programs -> comparisons on kx10 -> study table and figures.

Msaddek et al. (2018) compensate BSPLINE and CSPLINE errors by node insertion and leave open
whether the compensation costs cycle time and changes surface quality.  This module answers it
for vcnc's two test pieces (``vcnc testpiece --piece standard|paper``: CAM chords up to 1 mm and
up to 8 mm) against what a process engineer runs on an 840D (the G1 points in G642, and with
COMPCAD + G642), in one deterministic command that works from any folder and writes only
under its ``--out`` folder (``vcnc study paper --out DIR``); the repository's own results are
made with ``python -m controller.study.paper --out programs/study --figures docs/study
--programs programs``.

Steps:

0. without ``--programs``, write both test pieces (``vcnc testpiece --piece P``'s defaults) into
   ``OUT/programs/``;
1. per piece, compensate ``testpiece[_paper]_{bspline,cspline}.mpf`` (from ``--programs``,
   default ``OUT/programs/``) at every tolerance ε (10, 25, 50 µm) with the machine's path
   settings: ``OUT/testpiece[_paper]_<kind>_comp<µm>.mpf``; and write the linear program with
   its ``SOFT G64`` replaced by ``SOFT G642 CTOL=ε`` and ``SOFT COMPCAD G642 CTOL=ε``
   (:data:`LINEAR_MODAL_WORDS`): ``OUT/testpiece[_paper]_linear_{g642,compcad}_tol<µm>.mpf``;
2. per piece, tolerance and look-ahead buffer (``controller.lookahead_blocks`` = 20 and 100) run
   :func:`controller.study.comparison.compare` of the seven programs of :data:`VARIANTS`, with
   **the piece's linear program's points as the CAM reference**;
   ``OUT/compare[_paper]_tol<µm>_la<n>/comparison.json`` keeps each comparison as ``vcnc compare``
   writes it;
3. one row per piece × program × tolerance × look-ahead (:data:`ROW_KEYS`) -> ``OUT/study.csv``,
   ``OUT/study.json`` and the printed table (``OUT/study.md``);
4. figures: cycle time against Er, the critical zones before/after (the paper's Fig. 9) and the
   feed along the path, original against compensated (``--figures``, default ``OUT/figures``;
   :mod:`controller.study.paper_figures`).

The grid (programs, tolerances, buffers) and the result types are in
:mod:`controller.study.paper_spec`.

Definitions (as in the paper): **Er** = controller path against the CAM polyline (the linear
program's points), **E** = compensated controller path against the original (uncompensated)
controller path of the same interpolation.  ``compare``'s own ``max_e_change_mm`` is measured
against its first program (here the linear one, so it is almost Er); the study's ``max_e_mm``
is the paper's E.  The surface numbers are **proxies, not roughness**
(:mod:`controller.analysis.surface`).

**Motion time** (``motion_time_s``) is the feed + rapid time of ``cycle_time_by_category_s``:
the cycle time without the holds that are not motion (every test piece starts the spindle,
``S24000 M3``, an 8 s run-up hold on kx10, ``hold_time_s``).  The Δt % columns compare motion
times, of each ε variant against the program it was made from (:data:`BASE_VARIANT`: the
compensated spline against the original spline, G642 and COMPCAD + G642 against G1 + G64) and of
every program against G1 + G64; ``cycle_time_s`` stays in the rows.

The programs made without ε do not depend on the tolerance: they are simulated again in every
tolerance case and the study checks that they give identical numbers (a determinism check),
then prints them once per look-ahead.  Nothing in the outputs depends on the wall clock; the run
time goes to stderr only.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from controller import __version__
from controller.analysis import Curve, compensation_change
from controller.analysis.tables import write_csv, write_json
from controller.compensation import compensate_program
from controller.errors import CncError
from controller.io import atomic_write_bytes, atomic_write_text, write_figure
from controller.nc import read_program
from controller.path import PathSettings, build_path
from controller.study.comparison import compare
from controller.study.paper_figures import figures
from controller.planner import LimitReason
from controller.study.paper_spec import (
    BASE_VARIANT, FIGURE_TOLERANCE_MM, KINDS, LINEAR_MODAL_WORDS, LOOKAHEAD_BLOCKS, LOOKAHEAD_KEY,
    SIDE_LOOKAHEADS, TOLERANCES_MM, VARIANT_LABELS, VARIANTS, StudyCase, StudyResult, compensated_name,
    depends_on_tolerance, interpolation, modal_variant_name, motion_time_s, tolerance_um,
)
from controller.study.testpiece import MODES, PIECES, piece_spec, program_name, write_programs
from machine_models import load_machine

#: Default results folder (relative to the working directory) and the figures' subfolder of it.
DEFAULT_OUT = "vcnc-study"
FIGURES_DIR = "figures"
#: Resolution of the study figures, dots per inch.
FIGURE_DPI = 110

#: Sampling step of the path-curvature statistics, mm.
CURVATURE_STEP_MM = 0.01
#: metrics.json keys copied into every row, in this order.
METRIC_KEYS = (
    "cycle_time_s", "nominal_time_s", "slowdown", "time_share_below_90pct", "feed_dips",
    "max_er_error_mm", "rms_er_error_mm", "p95_er_error_mm", "max_contour_error_mm", "max_total_error_mm",
    "rms_total_error_mm", "cruise_feed_cv", "axis_acc_rms_mm_s2", "axis_jerk_rms_mm_s3", "acc_sign_changes",
    "curvature_jumps", "tangent_breaks", "blocks", "path_length_mm", "limit_violations",
)
#: Share of the run time each limit binds the velocity-limit curve (analysis.feed.binding_time_share):
#: every planner limit (:class:`controller.planner.LimitReason`, its names in lower case).
BINDING_KEYS = tuple(r.name.lower() for r in LimitReason)
ROW_KEYS = (
    ("piece", "variant", "label", "interpolation", "compensated", "tolerance_um", "lookahead_blocks", "program")
    + METRIC_KEYS
    + ("motion_time_s", "hold_time_s", "max_e_mm", "rms_e_mm", "motion_time_vs_base_pct", "motion_time_vs_linear_pct",
       "time_below_10pct_s", "path_max_curvature_1_mm", "path_min_radius_mm")
    + tuple(f"binding_share_{k}" for k in BINDING_KEYS)
)


def make_compensated(source_dir: Path, out_dir: Path, tolerances_mm: Sequence[float],
                     machine: str = "kx10", piece: str = "standard",
                     ) -> tuple[dict[tuple[str, float], Path], list[dict[str, Any]]]:
    """Compensate the BSPLINE and CSPLINE programs of ``piece`` at every tolerance.

    Returns ``{(kind, tolerance_mm): program path}`` and one summary dict per program (blocks,
    inserted points, Er of vcnc's path before and after, unresolved places).
    """
    model = load_machine(machine)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths, summaries = {}, []
    for kind in KINDS:
        source = source_dir / program_name(kind, piece)
        if not source.is_file():
            raise CncError(f"{source}: no such program (make it with `vcnc testpiece --piece {piece} "
                           f"-o {source_dir}`)")
        for tol in tolerances_mm:
            target = out_dir / compensated_name(kind, tol, piece)
            header = [f"; compensated by: python -m controller.study.paper (vcnc compensate {source.name} "
                      f"--tolerance {tol:g} -m {machine})  (vcnc {__version__})",
                      f"; node insertion after Msaddek et al. 2018, tolerance {tol:g} mm, machine {model.name}"]
            result = compensate_program(source, tol, model, header=header)
            atomic_write_bytes(target, result.output)
            paths[(kind, tol)] = target
            summaries.append({
                "piece": piece, "program": target.name, "source": source.name, "tolerance_um": tolerance_um(tol),
                "blocks_before": result.blocks_before, "blocks_after": result.blocks_after,
                "er_before_max_mm": result.er_before.max_mm, "er_after_max_mm": result.er_after.max_mm,
                "er_before_rms_mm": result.er_before.rms_mm, "er_after_rms_mm": result.er_after.rms_mm,
                "within_tolerance": result.within_tolerance, "unresolved": len(result.unresolved),
            })
    return paths, summaries


#: The linear program's modal line that :func:`modal_variant_text` replaces.
_G64_LINE = re.compile(r"^(N\d+ )SOFT G64$", re.MULTILINE)


def modal_variant_text(linear_text: str, variant: str, tolerance_mm: float) -> str:
    """The linear test piece's text with its ``SOFT G64`` line replaced by the modal words of
    ``variant`` (:data:`LINEAR_MODAL_WORDS`) at tolerance ε = ``tolerance_mm`` (mm), and a header
    comment saying so.  The points and every other block stay as they are."""
    words = LINEAR_MODAL_WORDS[variant].format(tol=tolerance_mm)
    text, n = _G64_LINE.subn(lambda m: m.group(1) + words, linear_text, count=1)
    if n != 1:
        raise CncError(f"linear test piece: no 'SOFT G64' block to replace by '{words}'")
    return f"; study variant: SOFT G64 replaced by {words}\n" + text


def make_modal_variants(linear: Path, out_dir: Path, tolerances_mm: Sequence[float],
                        piece: str = "standard") -> dict[tuple[str, float], Path]:
    """Write the G642 and COMPCAD + G642 variants of ``linear`` at every tolerance into ``out_dir``:
    ``{(variant, tolerance_mm): program path}`` (:func:`modal_variant_text`)."""
    text = linear.read_text()
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for variant in LINEAR_MODAL_WORDS:
        for tol in tolerances_mm:
            target = out_dir / modal_variant_name(variant, tol, piece)
            atomic_write_text(target, modal_variant_text(text, variant, tol))
            paths[(variant, tol)] = target
    return paths


def path_curvature(program: Path, machine: str = "kx10") -> dict[str, float]:
    """Largest curvature of the controller path (geometry only, 1/mm) and its radius (mm).

    Lines have zero curvature: a G1 corner is a tangent break (``tangent_breaks``), not a
    curvature; for the splines this is the curvature the feed has to slow down for.
    """
    prog = read_program(program)
    path = build_path(prog.blocks, PathSettings.from_machine(load_machine(machine)))
    s = path.sample_s(CURVATURE_STEP_MM)
    kappa = np.linalg.norm(path.evaluate(s, 2)[2], axis=1)
    kmax = float(kappa.max(initial=0.0))
    return {"path_max_curvature_1_mm": kmax, "path_min_radius_mm": 1.0 / kmax if kmax > 0 else math.inf}


def test_piece_programs(folder: Path, pieces: Sequence[str] = PIECES) -> list[Path]:
    """Write the programs of every test piece of ``pieces`` (``vcnc testpiece --piece P`` with its
    other defaults) into ``folder``."""
    written = []
    for piece in pieces:
        written += write_programs(folder, piece_spec(piece), MODES,
                                  f"vcnc testpiece --piece {piece} -o {folder} (by vcnc study paper)", __version__,
                                  piece=piece)
    return written


def run_study(out_dir: str | Path, *, source_dir: str | Path | None = None, machine: str = "kx10",
              pieces: Sequence[str] = PIECES, tolerances_mm: Sequence[float] = TOLERANCES_MM,
              lookaheads: Sequence[int] = LOOKAHEAD_BLOCKS, side_lookaheads: Sequence[int] = SIDE_LOOKAHEADS,
              workers: int | None = None, log=None) -> StudyResult:
    """Make the variants, compare and tabulate (see the module docstring); writes the made programs.

    Parameters
    ----------
    out_dir : path
        Where the compensated and modal-variant programs go (and later the tables, :func:`write_study`).
    source_dir : path, optional
        Folder with ``testpiece[_paper]_{linear,bspline,cspline}.mpf`` (``vcnc testpiece``'s names);
        default: they are written into ``out_dir / "programs"`` (:func:`test_piece_programs`).
    machine : machine model name or TOML file.
    pieces : the test pieces (:data:`PIECES`).
    tolerances_mm, lookaheads : the grid: ε (mm) and ``controller.lookahead_blocks``.
    side_lookaheads : extra buffers run only on the first piece at the tolerance nearest
        :data:`FIGURE_TOLERANCE_MM` (the side check where the buffer binds; empty to skip).
    workers : parallel processes of each comparison (default: cores).
    log : callable(str), optional
        Progress messages (default: none).
    """
    out_dir = Path(out_dir)
    say = log or (lambda _msg: None)
    if source_dir is None:
        source_dir = out_dir / "programs"
        say(f"writing the test piece programs into {source_dir}/")
        test_piece_programs(source_dir, pieces)
    source_dir = Path(source_dir)
    side_tol = min(tolerances_mm, key=lambda t: abs(t - FIGURE_TOLERANCE_MM))
    curvature: dict[Path, dict[str, float]] = {}
    cases, rows, side_rows, summaries = [], [], [], []
    for piece in pieces:
        linear = source_dir / program_name("linear", piece)
        if not linear.is_file():
            raise CncError(f"{linear}: no such program (make it with `vcnc testpiece --piece {piece} "
                           f"-o {source_dir}`)")
        say(f"{piece} piece: compensating {len(KINDS)} programs at {len(tolerances_mm)} tolerances")
        comp, summary = make_compensated(source_dir, out_dir, tolerances_mm, machine, piece)
        summaries += summary
        made = {(f"{kind}_comp", tol): prog for (kind, tol), prog in comp.items()}  # variant, ε -> program
        made.update(make_modal_variants(linear, out_dir, tolerances_mm, piece))
        grid = [(tol, la, False) for tol in tolerances_mm for la in lookaheads]
        if piece == pieces[0]:
            grid += [(side_tol, la, True) for la in side_lookaheads if la not in lookaheads]
        for tol, la, side in grid:
            programs = {v: made[(v, tol)] if depends_on_tolerance(v) else source_dir / program_name(v, piece)
                        for v in VARIANTS}
            for prog in programs.values():
                if prog not in curvature:
                    curvature[prog] = path_curvature(prog, machine)
            say(f"{piece} piece: comparing {len(programs)} programs, tolerance {tolerance_um(tol)} µm, "
                f"look-ahead {la} blocks")
            cmp = compare([str(p) for p in programs.values()], machine, overrides=[f"{LOOKAHEAD_KEY}={la}"],
                          reference=str(linear), workers=workers)
            case = StudyCase(tol, la, programs, cmp, piece)
            if side:
                side_rows.extend(case_rows(case, curvature))
            else:
                cases.append(case)
                rows.extend(case_rows(case, curvature))
    check_repeats(rows)
    side_rows += [r for r in rows
                  if r["piece"] == pieces[0] and math.isclose(r["tolerance_um"], tolerance_um(side_tol))]
    side_rows.sort(key=lambda r: (VARIANTS.index(r["variant"]), r["lookahead_blocks"]))
    return StudyResult(rows, tuple(cases), summaries, machine, side_rows)


def case_rows(case: StudyCase, curvature: dict[Path, dict[str, float]]) -> list[dict[str, Any]]:
    """One row per program of one comparison (:data:`ROW_KEYS`); E and Δt against :data:`BASE_VARIANT`."""
    cmp = case.comparison
    runs = dict(zip(case.programs, cmp.runs))
    metrics = dict(zip(case.programs, cmp.metrics()))
    motion = {v: motion_time_s(m) for v, m in metrics.items()}
    out = []
    for variant, program in case.programs.items():
        m = metrics[variant]
        row: dict[str, Any] = {
            "piece": case.piece, "variant": variant, "label": VARIANT_LABELS[variant],
            "interpolation": interpolation(variant), "compensated": variant.endswith("_comp"),
            "tolerance_um": tolerance_um(case.tolerance_mm), "lookahead_blocks": case.lookahead_blocks,
            "program": program.name,
        }
        row.update({k: m.get(k) for k in METRIC_KEYS})
        row["motion_time_s"] = motion[variant]
        row["hold_time_s"] = float(m["cycle_time_s"]) - motion[variant]
        row["max_e_mm"] = row["rms_e_mm"] = None
        row["motion_time_vs_base_pct"] = None
        base = BASE_VARIANT.get(variant)
        if base is not None:
            orig, new = runs[base], runs[variant]
            e = compensation_change(Curve.from_samples(orig.path_s_mm, orig.path_pos_mm, orig.path_line),
                                    Curve.from_samples(new.path_s_mm, new.path_pos_mm, new.path_line)).stats()
            row["max_e_mm"], row["rms_e_mm"] = float(e.max_mm), float(e.rms_mm)
            row["motion_time_vs_base_pct"] = _pct(motion[variant], motion[base])
        row["motion_time_vs_linear_pct"] = _pct(motion[variant], motion["linear"])
        row.update(curvature[program])
        row["time_below_10pct_s"] = crawl_time_s(m)
        shares = m.get("analysis", {}).get("feed", {}).get("binding_time_share", {})
        unknown = set(shares) - set(BINDING_KEYS)
        if unknown:
            raise RuntimeError(f"{program.name}: binding limits {sorted(unknown)} not in BINDING_KEYS")
        row.update({f"binding_share_{k}": float(shares.get(k, 0.0)) for k in BINDING_KEYS})
        out.append(row)
    return out


def crawl_time_s(metrics: dict[str, Any]) -> float | None:
    """Cutting time spent below 10 % of the programmed feed, s (first bin of the feed histogram)."""
    analysis = metrics.get("analysis", {})
    hist = analysis.get("feed", {}).get("histogram", {})
    edges, share = hist.get("edges_r"), hist.get("time_share")
    cutting_s = analysis.get("cycle", {}).get("cutting_s")
    if not edges or not share or cutting_s is None or not math.isclose(edges[1], 0.1):
        return None
    return float(share[0]) * float(cutting_s)


def _pct(value: float, base: float) -> float:
    return 100.0 * (value / base - 1.0)


#: Columns of a tolerance-free row (linear, bspline, cspline) that depend on the tolerance case.
_CASE_KEYS = ("tolerance_um", "motion_time_vs_base_pct")


def check_repeats(rows: Sequence[dict[str, Any]]) -> None:
    """The programs made without ε give the same numbers in every tolerance case (determinism)."""
    seen: dict[tuple[str, str, int], dict[str, Any]] = {}
    for row in rows:
        if depends_on_tolerance(row["variant"]):
            continue
        key = (row.get("piece", "standard"), row["variant"], row["lookahead_blocks"])
        values = {k: v for k, v in row.items() if k not in _CASE_KEYS}
        if key in seen and seen[key] != values:
            diff = [k for k in values if values[k] != seen[key][k]]
            raise RuntimeError(f"{row['program']} (look-ahead {key[2]}): different numbers in two tolerance cases: "
                               f"{', '.join(diff)}")
        seen.setdefault(key, values)


# --- the printed table -------------------------------------------------------------------------

#: (header, row key, scale, format) of the printed table.
TABLE_COLUMNS = (
    ("piece", "piece", None, "{}"),
    ("look-ahead", "lookahead_blocks", None, "{}"),
    ("program", "label", None, "{}"),
    ("ε (µm)", "tolerance_um", None, "{}"),
    ("blocks", "blocks", None, "{}"),
    ("motion (s), holds excl.", "motion_time_s", 1.0, "{:.2f}"),
    ("cycle (s)", "cycle_time_s", 1.0, "{:.2f}"),
    ("slowdown", "slowdown", 1.0, "{:.2f}"),
    ("Δt motion vs base", "motion_time_vs_base_pct", 1.0, "{:+.1f} %"),
    ("Δt motion vs G1 G64", "motion_time_vs_linear_pct", 1.0, "{:+.1f} %"),
    ("Er max (µm)", "max_er_error_mm", 1000.0, "{:.1f}"),
    ("Er RMS (µm)", "rms_er_error_mm", 1000.0, "{:.2f}"),
    ("E max (µm)", "max_e_mm", 1000.0, "{:.1f}"),
    ("contour max (µm)", "max_contour_error_mm", 1000.0, "{:.1f}"),
    ("total max (µm)", "max_total_error_mm", 1000.0, "{:.1f}"),
    ("min radius (mm)", "path_min_radius_mm", 1.0, "{:.3f}"),
    ("time < 90 % F", "time_share_below_90pct", 100.0, "{:.0f} %"),
    ("time < 10 % F (s)", "time_below_10pct_s", 1.0, "{:.2f}"),
    ("time at centripetal-jerk limit", "binding_share_centripetal_jerk", 100.0, "{:.0f} %"),
    ("time at knee-jerk limit", "binding_share_knee_jerk", 100.0, "{:.0f} %"),
    ("feed dips", "feed_dips", None, "{}"),
    ("cruise CV", "cruise_feed_cv", 1.0, "{:.4f}"),
    ("acc RMS (m/s²)", "axis_acc_rms_mm_s2", 0.001, "{:.3f}"),
    ("jerk RMS (m/s³)", "axis_jerk_rms_mm_s3", 0.001, "{:.1f}"),
    ("acc sign changes", "acc_sign_changes", None, "{}"),
    ("curvature jumps", "curvature_jumps", None, "{}"),
    ("tangent breaks", "tangent_breaks", None, "{}"),
)


def _cell(row: dict[str, Any], key: str, scale: float | None, fmt: str) -> str:
    value = row.get(key)
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if key == "tolerance_um" and not depends_on_tolerance(row["variant"]):
        return "–"
    return fmt.format(value * scale if scale is not None else value)


def table_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of the printed table: per piece and look-ahead, each program made without ε once
    (linear, bspline, cspline), each followed by its ε variants (:data:`BASE_VARIANT`) by ε."""
    out = []
    for piece, la in dict.fromkeys((r.get("piece", "standard"), r["lookahead_blocks"]) for r in rows):
        group = [r for r in rows if r.get("piece", "standard") == piece and r["lookahead_blocks"] == la]
        for base in (v for v in VARIANTS if not depends_on_tolerance(v)):
            out.append(next(r for r in group if r["variant"] == base))
            for variant in (v for v in VARIANTS if BASE_VARIANT.get(v) == base):
                out.extend(sorted((r for r in group if r["variant"] == variant), key=lambda r: r["tolerance_um"]))
    return out


def lookahead_table(side_rows: Sequence[dict[str, Any]]) -> str:
    """Markdown: motion time (s, holds excluded) and the time share the look-ahead binds, per program and buffer."""
    las = sorted({r["lookahead_blocks"] for r in side_rows})
    if not side_rows:
        return ""
    um = side_rows[0]["tolerance_um"]
    lines = [f"| program ({side_rows[0]['piece']} piece, ε = {um} µm) | "
             + " | ".join(f"look-ahead {n}" for n in las) + " |",
             "| --- |" + " ---: |" * len(las)]
    for variant in VARIANTS:
        cells = []
        for n in las:
            r = next((r for r in side_rows if r["variant"] == variant and r["lookahead_blocks"] == n), None)
            cells.append("–" if r is None else
                         f"{r['motion_time_s']:.2f} s ({100.0 * r['binding_share_lookahead']:.0f} %)")
        lines.append(f"| {VARIANT_LABELS[variant]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """The study table as Markdown (what the command prints and ``study.md`` holds)."""
    lines = ["| " + " | ".join(h for h, *_ in TABLE_COLUMNS) + " |",
             "|" + "|".join(" --- " if k in ("piece", "label") else " ---: " for _, k, *_ in TABLE_COLUMNS) + "|"]
    for row in table_rows(rows):
        lines.append("| " + " | ".join(_cell(row, k, s, f) for _, k, s, f in TABLE_COLUMNS) + " |")
    return "\n".join(lines) + "\n"


# --- outputs -------------------------------------------------------------------------------------

def write_study(result: StudyResult, out_dir: str | Path, fig_dir: str | Path | None = None) -> list[Path]:
    """``study.csv``, ``study.json``, ``study.md``, one ``compare_tol<µm>_la<n>/comparison.json``
    per case, and the figures (PNG) in ``fig_dir`` (default ``out_dir / "figures"``)."""
    out_dir = Path(out_dir)
    fig_dir = Path(fig_dir) if fig_dir is not None else out_dir / FIGURES_DIR
    out_dir.mkdir(parents=True, exist_ok=True)
    fig_dir.mkdir(parents=True, exist_ok=True)
    rows = [{k: r.get(k) for k in ROW_KEYS} for r in result.rows]
    written = [write_csv(out_dir / "study.csv", rows)]
    written.append(write_json(out_dir / "study.json", {
        "study": "Msaddek et al. 2018 open question: cycle time and surface proxies of compensation",
        "command": "python -m controller.study.paper", "vcnc_version": __version__, "machine": result.machine,
        "reference": "each piece's linear program's programmed points (testpiece[_paper]_linear.mpf)",
        "motion_time": "motion_time_s = feed + rapid of cycle_time_by_category_s (spindle run-up, tool change, "
                       "dwell excluded); the Δt % columns are on it",
        "pieces": list(dict.fromkeys(r["piece"] for r in rows)),
        "tolerances_um": sorted({r["tolerance_um"] for r in rows}),
        "lookahead_blocks": sorted({r["lookahead_blocks"] for r in rows}),
        "compensation": result.compensation, "rows": rows,
        "lookahead_side_check": [{k: r.get(k) for k in ROW_KEYS} for r in result.side_rows],
    }))
    if result.side_rows:
        written.append(write_csv(out_dir / "lookahead_side.csv",
                                 [{k: r.get(k) for k in ROW_KEYS} for r in result.side_rows]))
    written.append(atomic_write_text(out_dir / "study.md", printed(result)))
    for case in result.cases:
        stem = "compare" if case.piece == "standard" else f"compare_{case.piece}"
        sub = out_dir / f"{stem}_tol{tolerance_um(case.tolerance_mm):03d}_la{case.lookahead_blocks}"
        sub.mkdir(parents=True, exist_ok=True)
        written.append(write_json(sub / "comparison.json", case.comparison.metrics()))
    for name, fig in figures(result).items():
        written.append(write_figure(fig_dir / f"{name}.png", fig, dpi=FIGURE_DPI, metadata={"Software": None}))
    return written


def printed(result: StudyResult) -> str:
    """What the command prints (and ``study.md`` holds): the study table and the look-ahead check."""
    text = "## Study table\n\n" + markdown_table(result.rows)
    if result.side_rows:
        text += ("\n## Look-ahead side check: motion time (share of the time the look-ahead binds)\n\n"
                 + lookahead_table(result.side_rows))
    return text


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split(",") if v.strip())


def _ints(text: str) -> tuple[int, ...]:
    return tuple(int(v) for v in text.split(",") if v.strip())


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m controller.study.paper``: run the study, print the table, write the files."""
    parser = argparse.ArgumentParser(prog="python -m controller.study.paper", description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=DEFAULT_OUT, help=f"results folder (default {DEFAULT_OUT})")
    parser.add_argument("--figures", default=None, help=f"figures folder (default OUT/{FIGURES_DIR})")
    parser.add_argument("--programs", default=None, help="folder of testpiece[_paper]_{linear,bspline,cspline}.mpf "
                                                         "(default: written into OUT/programs)")
    parser.add_argument("-m", "--machine", default="kx10", help="machine model name or TOML file")
    parser.add_argument("--workers", type=int, default=None, help="parallel processes per comparison")
    parser.add_argument("--pieces", type=lambda s: tuple(v for v in s.split(",") if v.strip()), default=PIECES,
                        help="test pieces (default standard,paper)")
    parser.add_argument("--tolerances", type=_floats, default=TOLERANCES_MM,
                        help="ε list, mm (default 0.01,0.025,0.05)")
    parser.add_argument("--lookaheads", type=_ints, default=LOOKAHEAD_BLOCKS, help="buffer sizes (default 20,100)")
    parser.add_argument("--side-lookaheads", type=_ints, default=SIDE_LOOKAHEADS,
                        help="extra buffers at ε = 25 µm only (default 5,10; '' to skip)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    try:
        result = run_study(args.out, source_dir=args.programs, machine=args.machine, pieces=args.pieces,
                           tolerances_mm=args.tolerances,
                           lookaheads=args.lookaheads, side_lookaheads=args.side_lookaheads, workers=args.workers,
                           log=lambda msg: print(msg, file=sys.stderr, flush=True))
        write_study(result, args.out, args.figures)
    except CncError as exc:
        print(exc.render(), file=sys.stderr)
        return 2
    print(printed(result), end="")
    figures_dir = args.figures if args.figures is not None else Path(args.out) / FIGURES_DIR
    print(f"study written to {args.out}/ and {figures_dir}/ in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
