"""``vcnc compare``: JSON, CSV, figures and the report; a bad reference is exit 2."""

from __future__ import annotations

import io
import json

import pytest

from controller.cli.app import main
from types import SimpleNamespace
from controller.cli.compare import terminal_table
from rich.console import Console
import controller.study.comparison as comparison


def test_cli_writes_json_csv_figures_and_report(programs, tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", *map(str, programs), "--out", str(out), "--report", "--workers", "1"]) == 0
    data = json.loads((out / "comparison.json").read_text())
    assert [d["program"] for d in data] == ["lin.mpf", "bsp.mpf"]
    assert "cycle_time_s" in data[0] and "max_e_change_mm" in data[1]
    assert (out / "comparison.csv").read_text().startswith("metric,unit,")
    for name in ("paths", "er_along_path", "critical_zones"):
        assert (out / f"{name}.png").stat().st_size > 1000
    html = (out / "report.html").read_text()
    assert "<img" in html and "http://" not in html and "https://" not in html


def test_bad_reference_is_a_clear_error(programs, capsys):
    assert main(["compare", *map(str, programs), "--reference", "/no/such.csv"]) == 2
    assert "no such reference" in capsys.readouterr().err


def test_the_same_program_twice_is_two_columns(programs, tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", str(programs[0]), str(programs[0]), "--out", str(out), "--workers", "1"]) == 0
    data = json.loads((out / "comparison.json").read_text())
    assert [d["program"] for d in data] == ["lin.mpf", "lin.mpf (2)"]
    assert data[1]["max_e_change_mm"] == 0.0 and data[0]["cycle_time_s"] == data[1]["cycle_time_s"]
    assert "lin.mpf (2)" in capsys.readouterr().out


def test_the_terminal_table_shortens_names_only_while_they_stay_distinct():


    def headers(names):
        cmp = SimpleNamespace(names=names, reference="r", rows=[{"metric": "m", "unit": "", **dict.fromkeys(names, 1)}])
        return [c.header for c in terminal_table(cmp, "kx10", width=200)[0].columns[2:]]

    assert headers(["a/p.mpf", "b/q.mpf"]) == ["p", "q"]
    assert headers(["a/p.mpf", "b/p.mpf"]) == ["a/p.mpf", "b/p.mpf"]
    assert headers(["[red]x.mpf", "y.mpf"]) == ["\\[red]x", "y"]  # escaped: shown as typed


def test_long_names_fit_80_columns_whole_in_a_legend():



    names = [f"finishing_pass_customer_part_4711_revision_{r}_with_a_long_name.mpf" for r in "BC"] + ["s.mpf"]
    rows = [{"metric": "time_share_below_90pct_with_a_longer_name", "unit": "share", **dict.fromkeys(names, 0.1234)},
            {"metric": "axis_jerk_rms_mm_s3", "unit": "mm/s³", **dict.fromkeys(names, 71710.5)}]
    table, legend = terminal_table(SimpleNamespace(names=names, reference="r", rows=rows), "kx10", width=80)
    console = Console(width=80, record=True, file=io.StringIO())
    console.print(table)
    text = console.export_text()
    assert max(len(line) for line in text.splitlines()) <= 80
    assert [c.header for c in table.columns[2:]] == ["#1", "#2", "#3"]
    assert legend == [f"#{k + 1} = {n}" for k, n in enumerate(names)]
    assert "7.171e+04" in text and "…" not in text
    first_column = "".join(line.split("│")[1].strip() for line in text.splitlines() if line.startswith("│"))
    assert "time_share_below_90pct_with_a_longer_name" in first_column  # folded onto two lines, not cut
    wide, legend = terminal_table(SimpleNamespace(names=names, reference="r", rows=rows), "kx10", width=300)
    assert legend == [] and [c.header for c in wide.columns[2:]] == [n[:-4] for n in names]


def test_the_same_name_in_two_folders_keeps_both_and_writes_every_file(programs, tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    (a / "p.mpf").write_bytes(programs[0].read_bytes())
    (b / "p.mpf").write_bytes(programs[1].read_bytes())
    out = tmp_path / "cmp"
    assert main(["compare", str(a / "p.mpf"), str(b / "p.mpf"), "--out", str(out), "--workers", "1"]) == 0
    data = json.loads((out / "comparison.json").read_text())
    assert [d["program"] for d in data] == [str(a / "p.mpf"), str(b / "p.mpf")]
    feeds = sorted(p.name for p in out.glob("feed_*.png"))
    assert len(feeds) == 2 and all("/" not in n for n in feeds)


@pytest.mark.parametrize("text, message", [
    ("x_mm,y_mm,z_mm\n1,2,3\n4,abc,6\n", "ref.csv:3:2: y_mm must be a finite number, not 'abc'"),
    ("x_mm,y_mm,z_mm\n1,2,3\n4,nan,6\n", "ref.csv:3:2: y_mm must be a finite number, not 'nan'"),
    ("x_mm,y_mm,z_mm\n1,2,3\n4,5\n", "ref.csv:3:3: z_mm must be a finite number, not ''"),
    ("", "ref.csv:1: a reference CSV needs a header with the columns x_mm,y_mm,z_mm (the file is empty)"),
    ("a,b\n1,2\n", "ref.csv:1: a reference CSV needs a header with the columns x_mm,y_mm,z_mm (found a,b)"),
    ("x_mm,y_mm,z_mm\n1,2,3\n", "a reference CSV needs at least two points, found 1"),
])
def test_a_bad_reference_csv_is_a_located_error(programs, tmp_path, capsys, text, message):
    ref = tmp_path / "ref.csv"
    ref.write_text(text)
    out = tmp_path / "cmp"
    assert main(["compare", *map(str, programs), "--reference", str(ref), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert message.replace("ref.csv", str(ref)) in err and "Traceback" not in err
    assert not out.exists()


def test_an_unwritable_out_is_exit_3_before_any_simulation(programs, monkeypatch, capsys):

    monkeypatch.setattr(comparison, "compare", lambda *a, **k: pytest.fail("simulated first"))
    assert main(["compare", *map(str, programs), "--out", "/proc/vcnc-cmp"]) == 3
    assert "/proc/vcnc-cmp: cannot write the results there" in capsys.readouterr().err
