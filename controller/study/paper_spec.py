"""The paper study's design: which programs, tolerances and look-ahead buffers, and its result types.

The study (:mod:`controller.study.paper`) compares seven programs (:data:`VARIANTS`) of each
test piece of :data:`controller.study.testpiece.PIECES` (``vcnc testpiece --piece``): the
linear program as written (G1 + G64), the same points in G642 with CTOL = ε and with COMPCAD +
G642 (compressor and corner tolerance CTOL = ε: what a process engineer runs on an 840D), the
BSPLINE and CSPLINE programs, and both compensated at ε; for each tolerance ε of
:data:`TOLERANCES_MM` and each look-ahead buffer of :data:`LOOKAHEAD_BLOCKS`
(``controller.lookahead_blocks``).  One comparison is a :class:`StudyCase`; the whole study a
:class:`StudyResult`.  The figures (:mod:`controller.study.paper_figures`) are drawn for
:data:`FIGURE_TOLERANCE_MM` and :data:`FIGURE_LOOKAHEAD`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controller.study.comparison import Comparison

#: The spline interpolations that are compensated.
KINDS = ("bspline", "cspline")
#: The programs of every comparison, in this order (the first is the CAM reference's program).
VARIANTS = ("linear", "linear_g642", "linear_compcad", "bspline", "bspline_comp", "cspline", "cspline_comp")
#: The variants made from the linear program by replacing its ``SOFT G64`` line with these
#: modal words ({tol} = ε, mm): CTOL= sets the G642 corner tolerance and, under COMPCAD, the
#: compressor tolerance too (MD33100's role, ``controller.compress_pos_tol_mm``).
LINEAR_MODAL_WORDS = {"linear_g642": "SOFT G642 CTOL={tol:g}", "linear_compcad": "SOFT COMPCAD G642 CTOL={tol:g}"}
#: Variant -> the variant of the same points its E and Δt are measured against.  These
#: variants depend on ε; the others (linear, bspline, cspline) do not.
BASE_VARIANT = {"linear_g642": "linear", "linear_compcad": "linear", "bspline_comp": "bspline",
                "cspline_comp": "cspline"}
#: What each variant is, as the tables name it.
VARIANT_LABELS = {"linear": "G1 G64", "linear_g642": "G1 G642", "linear_compcad": "G1 COMPCAD G642",
                  "bspline": "BSPLINE", "bspline_comp": "BSPLINE comp.", "cspline": "CSPLINE",
                  "cspline_comp": "CSPLINE comp."}
#: The compensation tolerances ε, mm.
TOLERANCES_MM = (0.010, 0.025, 0.050)
#: The look-ahead buffers, blocks (the machine-model key they set).
LOOKAHEAD_BLOCKS = (20, 100)
LOOKAHEAD_KEY = "controller.lookahead_blocks"
#: Figures are drawn for this case (the paper's CAM tolerance and the kx10 default buffer).
FIGURE_TOLERANCE_MM = 0.025
FIGURE_LOOKAHEAD = 100
#: Side check at FIGURE_TOLERANCE_MM, on the standard piece: buffers small enough for the
#: look-ahead to bind.
SIDE_LOOKAHEADS = (5, 10)


def interpolation(variant: str) -> str:
    """"linear", "bspline" or "cspline": the interpolation of a variant's points."""
    return variant.split("_")[0]


#: The categories of ``cycle_time_by_category_s`` that are motion (the others are holds).
MOTION_CATEGORIES = ("feed", "rapid")


def motion_time_s(metrics: dict[str, Any]) -> float:
    """Motion time of a run, s: the :data:`MOTION_CATEGORIES` (feed + rapid) of its metrics'
    ``cycle_time_by_category_s``, i.e. the cycle time without the holds that are not motion
    (spindle run-up, tool change, dwell, other machine functions)."""
    by_category = metrics["cycle_time_by_category_s"]
    return float(sum(by_category[k] for k in MOTION_CATEGORIES))


def depends_on_tolerance(variant: str) -> bool:
    """True for the variants made at a tolerance ε (compensated, G642, COMPCAD)."""
    return variant in BASE_VARIANT


@dataclass(frozen=True, eq=False)
class StudyCase:
    """One comparison: a tolerance and a look-ahead buffer, the five programs."""

    tolerance_mm: float
    lookahead_blocks: int
    programs: dict[str, Path]  # variant -> program file
    comparison: Comparison  # of the programs, in VARIANTS order
    piece: str = "standard"  # one of PIECES


@dataclass(frozen=True, eq=False)
class StudyResult:
    """Everything the study computed: the rows, the cases, what the compensation did."""

    rows: list[dict[str, Any]]
    cases: tuple[StudyCase, ...]
    compensation: list[dict[str, Any]]
    machine: str
    side_rows: list[dict[str, Any]]  # the look-ahead side check (same keys as rows)

    def case(self, tolerance_mm: float, lookahead_blocks: int, piece: str = "standard") -> StudyCase:
        """The case of ``piece``, tolerance ``tolerance_mm`` (mm) and buffer ``lookahead_blocks``; KeyError if none."""
        for c in self.cases:
            if (c.piece == piece and math.isclose(c.tolerance_mm, tolerance_mm)
                    and c.lookahead_blocks == lookahead_blocks):
                return c
        raise KeyError(f"no case piece {piece}, tolerance {tolerance_mm} mm, look-ahead {lookahead_blocks}")


def tolerance_um(tolerance_mm: float) -> int:
    """The tolerance in whole µm (the study's tolerances are whole µm)."""
    return int(round(tolerance_mm * 1000.0))


def _prefix(piece: str) -> str:
    return "testpiece" if piece == "standard" else f"testpiece_{piece}"


def compensated_name(kind: str, tolerance_mm: float, piece: str = "standard") -> str:
    """``testpiece[_paper]_<kind>_comp<µm, 3 digits>.mpf``."""
    return f"{_prefix(piece)}_{kind}_comp{tolerance_um(tolerance_mm):03d}.mpf"


def modal_variant_name(variant: str, tolerance_mm: float, piece: str = "standard") -> str:
    """``testpiece[_paper]_<variant>_tol<µm, 3 digits>.mpf`` (variants of :data:`LINEAR_MODAL_WORDS`)."""
    return f"{_prefix(piece)}_{variant}_tol{tolerance_um(tolerance_mm):03d}.mpf"
