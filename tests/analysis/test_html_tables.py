"""Report tables: one formatting rule per unit (0 within rounding is "0") and tables that fit
a 1300 px window (abbreviated headers with a legend, else split), losing no cell."""

import re

import pytest

from controller.analysis.html_report import TABLE_WIDTH_PX, table_html, table_width_px
from controller.analysis.tables import UNIT_RESOLUTION, comparison_table, format_value, rich_table


@pytest.mark.parametrize("value, unit, text", [
    (3.9e-14, "mm", "0"), (-3.9e-14, "mm", "0"), (4.9e-7, "mm", "0"), (5.1e-7, "mm", "5.1e-07"),
    (0.2208123, "mm", "0.2208"), (1e-8, "%", "0"), (3e-7, "%", "3e-07"), (2e-10, "ratio", "0"),
    (3.9e-14, "", "3.9e-14"), (0.0, "", "0"), (float("nan"), "mm", "–"), (None, "mm", "–"),
    (True, "", "yes"), (29, "mm", "29"),
])
def test_one_rule_per_unit(value, unit, text):
    assert format_value(value, unit) == text


def _metrics(k):
    return {"cycle_time_s": 10.0 + k, "max_er_error_mm": 3.9e-14 if k == 0 else 0.1 * k,
            "slowdown": 1.0 + 0.01 * k, "feed_dips": 29 + k}


def _tables(text):
    out = []
    for table in re.findall(r"<table>(.*?)</table>", text):
        head = [re.sub("<.*?>", "", h) for h in re.findall(r"<th[^>]*>(.*?)</th>", table)]
        body = [[re.sub("<.*?>", "", c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row)]
                for row in re.findall(r"<tr>(.*?)</tr>", table.split("</thead>")[1])]
        out.append((head, body))
    return out


@pytest.mark.parametrize("n, name_len", [(3, 12), (3, 40), (8, 40), (14, 60)])
def test_comparison_tables_fit_and_lose_nothing(n, name_len):
    names = [f"p{k}_".ljust(name_len, "x") + ".mpf" for k in range(n)]
    rows = comparison_table([_metrics(k) for k in range(n)], names)
    text = table_html(rows)
    tables = _tables(text)
    for head, body in tables:  # every table within the budget
        assert table_width_px(head, body) <= TABLE_WIDTH_PX
    assert "e-14" not in text and ">0<" in text  # Er of the CAM program itself is 0
    # every cell of every row is shown once, whatever the layout (headers resolved via the legend)
    legend = dict(line.split(" = ", 1) for line in re.findall(r'<p class="legend">(.*?)</p>', text)[0].split("<br>")) \
        if 'class="legend"' in text else {}
    seen = {}
    for head, body in tables:
        for cells in body:
            for h, c in zip(head, cells):
                full = h
                for short, name in sorted(legend.items(), key=lambda kv: -len(kv[0])):
                    full = re.sub(rf"{re.escape(short)}(?!\d)", name, full)
                seen.setdefault((cells[0], full), c)
    for row in rows:
        for col, value in row.items():
            expected = format_value(value, "%" if col.endswith("(%)") else row["unit"])
            assert seen[(row["metric"], col)] == expected
    if n == 3 and name_len == 12:
        assert len(tables) == 1 and not legend  # a small table stays as it is


def test_rich_table_uses_the_same_rule():
    rows = comparison_table([_metrics(0), _metrics(1)], ["a", "b"])
    table = rich_table(rows)
    cells = [list(col.cells) for col in table.columns]
    k = [r["metric"] for r in rows].index("max_er_error_mm")
    assert cells[2][k] == "0"
