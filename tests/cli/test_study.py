"""``vcnc study paper``: works from any folder and writes only under --out (a cut-down grid)."""

from __future__ import annotations

import pytest

import controller.study.paper as paper
from controller.cli.app import main
from controller.study.testpiece import piece_spec


@pytest.fixture
def small_study(monkeypatch):
    """Two passes of each test piece, one tolerance, one look-ahead (the full study takes minutes)."""
    monkeypatch.setattr(paper, "piece_spec", lambda piece: piece_spec(piece, passes=2, x_range_mm=(50.0, 70.0)))
    for key, value in (("tolerances_mm", (0.025,)), ("lookaheads", (20,)), ("side_lookaheads", ())):
        monkeypatch.setitem(paper.run_study.__kwdefaults__, key, value)


def test_the_study_runs_from_any_folder_and_writes_only_under_out(small_study, tmp_path, monkeypatch, capsys):
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    out = tmp_path / "results"
    assert main(["study", "paper", "--out", str(out), "--workers", "1"]) == 0
    assert list(cwd.iterdir()) == []  # nothing in the working folder (no docs/study, no programs/)
    names = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert {"programs/testpiece_linear.mpf", "programs/testpiece_bspline.mpf", "programs/testpiece_cspline.mpf",
            "programs/testpiece_paper_linear.mpf", "study.csv", "study.json", "study.md"} <= names
    assert any(n.startswith("figures/") and n.endswith(".png") for n in names)
    assert "Study table" in capsys.readouterr().out


def test_an_unwritable_out_is_exit_3_before_any_work(monkeypatch, capsys):
    monkeypatch.setattr(paper, "run_study", lambda *a, **k: pytest.fail("started the study"))
    assert main(["study", "paper", "--out", "/proc/vcnc-study"]) == 3
    assert "cannot write the results there" in capsys.readouterr().err
