"""Analysis: tables + figures + run context -> ONE self-contained ``report.html``.

The file opens in any browser with no network and no JavaScript: figures are embedded as base64
PNG ``data:`` URIs (with their pixel size, so the layout does not jump), the CSS is inline, and
nothing refers to an external URL (the PNG "Software" metadata, which names a web site, is
dropped).  It is written atomically (:mod:`controller.io`).

    write_report(outdir / "report.html", "BSPLINE vs compensated", tables={"Comparison": rows},
                 figures=[("Error along the path", fig)], machine_dict=machine_as_dict,
                 command_line=" ".join(sys.argv), version=controller.__version__)
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from controller.analysis.tables import cell_unit, columns, flatten_metrics, format_value
from controller.io import atomic_write_text

DEFAULT_DPI = 100

_CSS = """
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
       margin: 0; color: #1d2125; background: #f6f7f9; }
header { background: #23313f; color: #fff; padding: 18px 32px; }
header h1 { margin: 0 0 6px; font-size: 22px; }
header .meta { font-size: 12px; opacity: .85; }
main { max-width: 1280px; margin: 0 auto; padding: 16px 32px 48px; box-sizing: border-box; }
nav { background: #fff; border: 1px solid #dde1e6; border-radius: 6px; padding: 8px 16px; margin: 16px 0; }
nav a { margin-right: 14px; color: #0b5cad; text-decoration: none; }
section { background: #fff; border: 1px solid #dde1e6; border-radius: 6px; padding: 12px 20px;
          margin: 16px 0; overflow-x: auto; }
h2 { font-size: 17px; margin: 6px 0 12px; }
table { border-collapse: collapse; font-size: 12.5px; }
th, td { border-bottom: 1px solid #e6e9ed; padding: 3px 10px; text-align: right; white-space: nowrap; }
th { background: #eef1f4; position: sticky; top: 0; white-space: normal; vertical-align: bottom; }
td.key, th.key { text-align: left; }
p.legend { font-size: 12.5px; margin: 4px 0 8px; }
tr:nth-child(even) td { background: #fafbfc; }
figure { margin: 8px 0 20px; }
figure img { max-width: 100%; height: auto; border: 1px solid #e6e9ed; }
figcaption { font-size: 12.5px; color: #4a5560; margin-top: 4px; }
pre { background: #f0f2f5; padding: 8px 12px; border-radius: 4px; white-space: pre-wrap;
      word-break: break-all; font-size: 12px; }
footer { font-size: 11px; color: #6a737d; text-align: center; padding: 12px; }
"""

_KEY_COLUMNS = ("metric", "unit", "key", "name", "zone", "label")


def figure_png_base64(fig, dpi: int = DEFAULT_DPI) -> tuple[str, int, int]:
    """(base64 PNG, width px, height px) of a matplotlib Figure (no external metadata)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    data = buffer.getvalue()
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    return base64.b64encode(data).decode("ascii"), width, height


def _items(obj) -> list[tuple[str, Any]]:
    if obj is None:
        return []
    if isinstance(obj, Mapping):
        return [(str(k), v) for k, v in obj.items()]
    return [(str(k), v) for k, v in obj]


def _anchor(prefix: str, k: int) -> str:
    return f"{prefix}-{k + 1}"


#: The width a table may take, px: what ``main`` leaves inside a section at a 1300 px window
#: (main 1280 px at most, less its 2×32 px padding, the section's 2×20 px padding and borders).
TABLE_WIDTH_PX = 1280 - 2 * 32 - 2 * 20 - 2
#: Width estimate of the table font (12.5 px system sans): a digit or lower-case letter is at
#: most 0.58 em wide, so 7.3 px per character bounds the text; each cell adds 2×10 px padding.
CHAR_PX = 7.3
CELL_PADDING_PX = 20


def _cell_width_px(text: str) -> float:
    return len(text) * CHAR_PX + CELL_PADDING_PX


def table_width_px(header: Sequence[str], body: Sequence[Sequence[str]]) -> float:
    """Upper estimate of a table's width, px: per column its widest cell (cells do not wrap) or
    the longest word of its header (headers wrap at spaces)."""
    total = 0.0
    for k, head in enumerate(header):
        cells = [row[k] for row in body if k < len(row)]
        total += max(_cell_width_px(c) for c in cells + [max(head.split() or [""], key=len)])
    return total


def _short_headers(cols: Sequence[str]) -> tuple[dict[str, str], list[str]]:
    """``#1``, ``#2``, … for the value columns (not key, not ``(%)``) and the same numbers in the
    change columns' names; and the legend lines ``#1 = <name>``."""
    values = [c for c in cols if c not in _KEY_COLUMNS and not c.endswith("(%)")]
    short = {c: f"#{k + 1}" for k, c in enumerate(values)}
    for c in cols:
        if c.endswith("(%)"):
            text = c
            for name in sorted(values, key=len, reverse=True):  # longest first: a name inside another
                text = text.replace(name, short[name])
            short[c] = text
    return short, [f"#{k + 1} = {c}" for k, c in enumerate(values)]


def _render_table(rows, cols, header) -> str:
    head = "".join(f'<th class="{"key" if c in _KEY_COLUMNS else ""}">{html.escape(header.get(c, c))}</th>'
                   for c in cols)
    body = []
    for row in rows:
        cells = "".join(f'<td class="{"key" if c in _KEY_COLUMNS else ""}">'
                        f"{html.escape(format_value(row.get(c), cell_unit(row, c)))}</td>" for c in cols)
        body.append(f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _width(rows, cols, header) -> float:
    body = [[format_value(row.get(c), cell_unit(row, c)) for c in cols] for row in rows]
    return table_width_px([header.get(c, c) for c in cols], body)


def table_html(rows: Sequence[Mapping[str, Any]], width_px: float = TABLE_WIDTH_PX) -> str:
    """An HTML table of rows (dicts), keys as header, values through ``format_value`` with each
    cell's unit (:func:`~controller.analysis.tables.cell_unit`), no wider than ``width_px``
    (:func:`table_width_px`) where it can be made so:

    1. as it is, if it fits;
    2. else the value columns' headers become ``#1``, ``#2``, … (change columns ``#2 vs #1 (%)``)
       with a legend above the table naming each in full;
    3. else it is split, the key columns repeated: the values, then the changes, each in as many
       tables as needed to fit.
    """
    if not rows:
        return "<p><em>(empty)</em></p>"
    cols = columns(rows)
    if _width(rows, cols, {}) <= width_px:
        return _render_table(rows, cols, {})
    header, legend = _short_headers(cols)
    legend_html = (f'<p class="legend">{"<br>".join(html.escape(line) for line in legend)}</p>' if legend else "")
    if _width(rows, cols, header) <= width_px:
        return legend_html + _render_table(rows, cols, header)
    keys = [c for c in cols if c in _KEY_COLUMNS]
    parts = [legend_html]
    for group in ([c for c in cols if c not in _KEY_COLUMNS and not c.endswith("(%)")],
                  [c for c in cols if c.endswith("(%)")]):
        chunk: list[str] = []
        for c in group:  # greedily, as many columns per table as fit (at least one)
            if chunk and _width(rows, keys + chunk + [c], header) > width_px:
                parts.append(_render_table(rows, keys + chunk, header))
                chunk = []
            chunk.append(c)
        if chunk:
            parts.append(_render_table(rows, keys + chunk, header))
    return "".join(parts)


def render_report(title: str, tables=None, figures=None, machine_dict: Mapping[str, Any] | None = None,
                  command_line: str = "", version: str = "", *, notes: str = "",
                  generated: str | None = None, dpi: int = DEFAULT_DPI) -> str:
    """The report's HTML text (see :func:`write_report` for the arguments)."""
    tables, figures = _items(tables), _items(figures)
    when = generated or _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    nav = [f'<a href="#{_anchor("table", k)}">{html.escape(n)}</a>' for k, (n, _) in enumerate(tables)]
    nav += [f'<a href="#{_anchor("figure", k)}">{html.escape(n)}</a>' for k, (n, _) in enumerate(figures)]
    if machine_dict:
        nav.append('<a href="#machine">Machine</a>')
    parts = [f"<header><h1>{html.escape(title)}</h1><div class=\"meta\">vcnc {html.escape(version)} · "
             f"generated {html.escape(when)}</div></header><main>"]
    if nav:
        parts.append(f"<nav>{''.join(nav)}</nav>")
    parts.append(f'<section id="run"><h2>Run</h2><pre>{html.escape(command_line or "(not given)")}</pre>'
                 + (f"<p>{html.escape(notes)}</p>" if notes else "") + "</section>")
    for k, (name, rows) in enumerate(tables):
        parts.append(f'<section id="{_anchor("table", k)}"><h2>{html.escape(name)}</h2>{table_html(list(rows))}</section>')
    for k, (caption, fig) in enumerate(figures):
        data, width, height = figure_png_base64(fig, dpi)
        parts.append(f'<section id="{_anchor("figure", k)}"><h2>{html.escape(caption)}</h2><figure>'
                     f'<img src="data:image/png;base64,{data}" width="{width}" height="{height}" '
                     f'alt="{html.escape(caption, quote=True)}"><figcaption>{html.escape(caption)}</figcaption>'
                     "</figure></section>")
    if machine_dict:
        rows = [{"key": k, "value": v} for k, v in flatten_metrics(machine_dict).items()]
        parts.append(f'<section id="machine"><h2>Machine</h2>{table_html(rows)}</section>')
    parts.append(f"</main><footer>vcnc {html.escape(version)} — a simulation of what the controller "
                 "would do; the surface measures are proxies, not roughness.</footer>")
    return ('<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>"
            + "".join(parts) + "</body></html>\n")


def write_report(path: str | os.PathLike, title: str, tables=None, figures=None,
                 machine_dict: Mapping[str, Any] | None = None, command_line: str = "",
                 version: str = "", *, notes: str = "", dpi: int = DEFAULT_DPI) -> Path:
    """Write ONE self-contained HTML report (atomic).

    Parameters
    ----------
    path : path-like
        Output file, e.g. ``outdir / "report.html"`` (parent directories are created).
    title : str
    tables : mapping or sequence of (name, rows)
        Each rows is a list of dicts (e.g. :func:`~controller.analysis.tables.comparison_table`).
    figures : mapping or sequence of (caption, matplotlib.figure.Figure)
        Embedded as base64 PNG at ``dpi``.
    machine_dict : mapping, optional
        The machine model as a (nested) dict, shown flattened.
    command_line : str
        The command that made the report (shown verbatim).
    version : str
        vcnc version.
    notes : str
        A free paragraph under the command line.

    Returns
    -------
    Path
        The written file.
    """
    text = render_report(title, tables, figures, machine_dict, command_line, version, notes=notes, dpi=dpi)
    return atomic_write_text(path, text, parents=True)
