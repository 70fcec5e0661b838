"""The paper study (controller.study.paper) on cut-down test pieces (both): one tolerance, one look-ahead."""

from __future__ import annotations

import csv
import json

import pytest

from controller.compensation import ER_MARGIN_MM
from controller.errors import CncError
from controller.planner import LimitReason
from controller.study.paper import (
    BINDING_KEYS, ROW_KEYS, check_repeats, main, markdown_table, modal_variant_text, run_study, write_study,
)
from controller.study.paper_spec import (
    BASE_VARIANT, LINEAR_MODAL_WORDS, MOTION_CATEGORIES, VARIANTS, compensated_name, modal_variant_name,
)
from controller.study.testpiece import MODES, PIECES, piece_spec, write_programs

TOL_MM = 0.025


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """Both pieces, two passes over x in [50, 70] mm (the V crease at x = 62 mm and one pass-end
    link): ~50 blocks (standard), fewer (paper)."""
    root = tmp_path_factory.mktemp("study")
    src, out, figs = root / "programs", root / "out", root / "figs"
    for piece in PIECES:
        write_programs(src, piece_spec(piece, passes=2, x_range_mm=(50.0, 70.0)), MODES, "test", "0", piece=piece)
    result = run_study(out, source_dir=src, tolerances_mm=(TOL_MM,), lookaheads=(20,), side_lookaheads=(),
                       workers=1)
    written = write_study(result, out, figs)
    return result, out, figs, written


def test_one_row_per_program_with_every_key(study):
    result, *_ = study
    assert [(r["piece"], r["variant"]) for r in result.rows] == [(p, v) for p in PIECES for v in VARIANTS]
    for row in result.rows:
        assert set(ROW_KEYS) <= set(row)
        assert row["tolerance_um"] == 25 and row["lookahead_blocks"] == 20
        assert row["cycle_time_s"] > 0 and row["blocks"] > 0


def test_rows_are_consistent(study):
    result, *_ = study
    for piece in PIECES:
        _check_rows(piece, {r["variant"]: r for r in result.rows if r["piece"] == piece})


def _check_rows(piece, rows):
    assert rows["linear"]["max_er_error_mm"] == pytest.approx(0.0, abs=1e-9)  # the reference itself
    for kind in ("bspline", "cspline"):
        orig, comp = rows[kind], rows[f"{kind}_comp"]
        assert comp["compensated"] and not orig["compensated"]
        assert comp["program"] == compensated_name(kind, TOL_MM, piece)
        assert comp["blocks"] > orig["blocks"]  # nodes were inserted
        assert orig["max_er_error_mm"] > TOL_MM  # the crease makes the original splines miss
        assert comp["max_er_error_mm"] <= TOL_MM + ER_MARGIN_MM + 1e-4  # simulate's Er, a finer sampling
        assert orig["max_e_mm"] is None and comp["max_e_mm"] > 0.0  # E: compensated vs original path
        assert comp["motion_time_vs_base_pct"] == pytest.approx(
            100.0 * (comp["motion_time_s"] / orig["motion_time_s"] - 1.0))
        assert 0.0 < comp["path_min_radius_mm"] == pytest.approx(1.0 / comp["path_max_curvature_1_mm"])
        shares = sum(comp[f"binding_share_{k}"] for k in BINDING_KEYS)
        assert 0.0 < shares <= 1.0 + 1e-9
        assert 0.0 <= comp["time_below_10pct_s"] < comp["cycle_time_s"]


def test_motion_time_is_the_cycle_time_without_the_holds(study):
    """motion = feed + rapid of the run's categories; cycle = motion + holds (every other category)."""
    result, *_ = study
    rows = {(r["piece"], r["variant"]): r for r in result.rows}
    for case in result.cases:
        for variant, m in zip(case.programs, case.comparison.metrics()):
            row = rows[(case.piece, variant)]
            by = m["cycle_time_by_category_s"]
            holds = sum(v for k, v in by.items() if k not in MOTION_CATEGORIES)
            assert row["motion_time_s"] == by["feed"] + by["rapid"]
            assert row["hold_time_s"] == pytest.approx(holds, rel=1e-12, abs=1e-12)
            assert row["cycle_time_s"] == pytest.approx(row["motion_time_s"] + holds, rel=1e-12)
            assert by["spindle"] > 0.0 and row["hold_time_s"] >= by["spindle"]  # S24000 M3: the run-up hold
            base = BASE_VARIANT.get(variant)
            if base is not None:
                assert row["motion_time_vs_base_pct"] == 100.0 * (row["motion_time_s"]
                                                                  / rows[(case.piece, base)]["motion_time_s"] - 1.0)
            assert row["motion_time_vs_linear_pct"] == 100.0 * (row["motion_time_s"]
                                                                / rows[(case.piece, "linear")]["motion_time_s"] - 1.0)


def test_g642_and_compcad_rows_stay_within_the_tolerance_of_the_cam_points(study):
    result, out, *_ = study
    for piece in PIECES:
        rows = {r["variant"]: r for r in result.rows if r["piece"] == piece}
        for variant, words in LINEAR_MODAL_WORDS.items():
            row = rows[variant]
            assert row["program"] == modal_variant_name(variant, TOL_MM, piece)
            text = (out / row["program"]).read_text()
            assert words.format(tol=TOL_MM) in text and "SOFT G64\n" not in text
            assert row["interpolation"] == "linear" and not row["compensated"]
            assert row["max_er_error_mm"] <= TOL_MM + 0.001  # Er: against the CAM points (linear program)
            assert row["max_e_mm"] > 0.0  # E: against the G64 path (two-way, so it may exceed Er)
        assert rows["linear_g642"]["tangent_breaks"] < rows["linear"]["tangent_breaks"]  # corners are rounded


def test_modal_variant_needs_the_g64_block():
    assert modal_variant_text("N10 G90\nN20 SOFT G64\nN30 M30\n", "linear_g642", 0.01).endswith(
        "N10 G90\nN20 SOFT G642 CTOL=0.01\nN30 M30\n")
    with pytest.raises(CncError, match="SOFT G64"):
        modal_variant_text("N10 G90\nN20 SOFT G642\n", "linear_compcad", 0.01)


def test_binding_keys_are_every_planner_limit():
    assert set(BINDING_KEYS) == {r.name.lower() for r in LimitReason}


def test_files_match_the_rows(study):
    result, out, figs, written = study
    with open(out / "study.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    assert list(table[0]) == list(ROW_KEYS) and len(table) == len(result.rows)
    data = json.loads((out / "study.json").read_text())
    for row, line, obj in zip(result.rows, table, data["rows"]):
        assert float(line["cycle_time_s"]) == obj["cycle_time_s"] == row["cycle_time_s"]
        assert int(line["blocks"]) == obj["blocks"] == row["blocks"]
    printed = (out / "study.md").read_text()
    assert markdown_table(result.rows) in printed
    for row in result.rows:
        assert f"| {row['cycle_time_s']:.2f} |" in printed and f"| {row['motion_time_s']:.2f} |" in printed
    assert (out / "compare_tol025_la20" / "comparison.json").is_file()
    assert (out / "compare_paper_tol025_la20" / "comparison.json").is_file()
    for name in ("study_cycle_time_vs_er", "study_critical_zones", "study_feed_original_vs_compensated",
                 "study_paper_critical_zones", "study_paper_feed_original_vs_compensated"):
        assert (figs / f"{name}.png").stat().st_size > 10_000
    assert all(p.exists() for p in written)


def test_repeated_originals_must_agree():
    row = {"piece": "standard", "variant": "bspline", "compensated": False, "lookahead_blocks": 20,
           "program": "b.mpf", "tolerance_um": 10, "cycle_time_s": 21.4, "motion_time_vs_base_pct": None}
    check_repeats([row, dict(row, tolerance_um=25)])  # only the case columns differ
    with pytest.raises(RuntimeError, match="cycle_time_s"):
        check_repeats([row, dict(row, tolerance_um=25, cycle_time_s=21.5)])
    check_repeats([row, dict(row, piece="paper", cycle_time_s=21.5)])  # another piece: another program


def test_missing_programs_is_a_clean_error(tmp_path, capsys):
    assert main(["--programs", str(tmp_path), "--out", str(tmp_path / "o"), "--figures", str(tmp_path / "f")]) == 2
    assert "testpiece_linear.mpf: no such program" in capsys.readouterr().err


def test_readme_shows_the_shipped_study_table():
    """programs/README.md "The study" copies what the command printed (programs/study/study.md)."""
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    printed = (repo / "programs" / "study" / "study.md").read_text()
    readme = (repo / "programs" / "README.md").read_text()
    table = [line for line in printed.splitlines() if line.startswith("|")]
    assert len(table) > 20 and all(line in readme for line in table)
    with open(repo / "programs" / "study" / "study.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    data = json.loads((repo / "programs" / "study" / "study.json").read_text())
    assert data["pieces"] == list(PIECES)
    assert len(rows) == len(PIECES) * len(VARIANTS) * len(data["tolerances_um"]) * len(data["lookahead_blocks"])
