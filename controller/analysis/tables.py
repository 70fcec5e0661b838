"""Analysis: metrics of several runs -> comparison rows, CSV/JSON files (atomic, :mod:`controller.io`).

Metrics are plain (nested) dicts, dataclasses or both; :func:`flatten_metrics` turns them into
``{"slowdown.cycle.ratio": 1.23, ...}`` with dotted keys, scalars only.  A comparison table is a
``list[dict]`` — one row per metric, one column per run, plus the relative change of every run
against the baseline — that :func:`rich_table` prints and :func:`write_csv` saves.
"""

from __future__ import annotations

import csv
import dataclasses
import enum
import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rich.table import Table

from controller.io import atomic_write_text

# unit by name suffix (names carry units), longest suffix first
_UNITS = (("_mm_s3", "mm/s³"), ("_mm_s2", "mm/s²"), ("_mm_s", "mm/s"), ("_1_mm", "1/mm"), ("_per_s", "1/s"),
          ("_mm", "mm"), ("_rad", "rad"), ("_pct", "%"), ("_r", "ratio"), ("_s", "s"))
_AXES = ("x", "y", "z")


def unit_of(key: str) -> str:
    """Unit of a metric from its name's suffix (``max_mm`` -> "mm"); "" if none."""
    parts = key.split(".")
    leaf = parts[-2] if len(parts) > 1 and parts[-1] in _AXES else parts[-1]
    if "share" in leaf:
        return "share"
    for suffix, unit in _UNITS:
        if leaf.endswith(suffix):
            return unit
    return "ratio" if leaf == "ratio" else ""


def to_jsonable(obj: Any) -> Any:
    """JSON-ready copy: dataclasses and mappings -> dicts, sequences and arrays -> lists, numpy
    scalars -> Python, enums -> names, paths -> str, NaN/±inf -> None (JSON has no NaN)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, enum.Enum):
        return obj.name
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def flatten_metrics(metrics: Any, prefix: str = "") -> dict[str, float | int | str | bool | None]:
    """Scalars of a nested metrics structure under dotted keys.

    Three-element numeric tuples (per-axis values) become ``key.x``, ``key.y``, ``key.z``; other
    sequences (zones, arrays) are left out: they are not table material.
    """
    data = to_jsonable(metrics)
    out: dict[str, Any] = {}

    def walk(value, key):
        if isinstance(value, dict):
            for k, v in value.items():
                walk(v, f"{key}.{k}" if key else str(k))
        elif isinstance(value, list):
            if len(value) == 3 and all(isinstance(v, (int, float)) or v is None for v in value):
                for axis, v in zip(_AXES, value):
                    out[f"{key}.{axis}"] = v
        else:
            out[key] = value

    walk(data, prefix)
    return out


#: A baseline smaller than this fraction of the compared value gives no percentage.
RELATIVE_FLOOR = 1e-6


def comparison_table(metrics_list: Sequence[Any], names: Sequence[str], *, baseline: int = 0,
                     keys: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """One row per metric, one column per run, and the change of each run against the baseline.

    Parameters
    ----------
    metrics_list : sequence of dict (or dataclass)
        The metrics of each run (nested; see :func:`flatten_metrics`).
    names : sequence of str
        Column name of each run (unique).
    baseline : int
        Index of the run the others are compared with.
    keys : sequence of str, optional
        Metrics to show (dotted keys), in this order; default: every key, in first-seen order.

    Returns
    -------
    list of dict
        Keys ``"metric"``, ``"unit"``, each name, and ``"<name> vs <baseline name> (%)"`` for
        every other run: 100·(value / baseline − 1), None if not numeric or the baseline is 0
        (or below ``RELATIVE_FLOOR`` of the value: numerically zero).
    """
    if len(metrics_list) != len(names) or len(set(names)) != len(names):
        raise ValueError("comparison_table: need one unique name per metrics dict")
    if not 0 <= baseline < len(names):
        raise ValueError(f"comparison_table: baseline {baseline} out of range")
    flat = [flatten_metrics(m) for m in metrics_list]
    if keys is None:
        keys = list(dict.fromkeys(k for f in flat for k in f))
    base = names[baseline]
    rows = []
    for key in keys:
        row: dict[str, Any] = {"metric": key, "unit": unit_of(key)}
        for name, f in zip(names, flat):
            row[name] = f.get(key)
        b = row[base]
        for name in names:
            if name == base:
                continue
            v = row[name]
            numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (v, b))
            # a change against a zero baseline (e.g. Er of the CAM program itself, 1e-14 mm) means nothing
            meaningful = numeric and abs(b) > RELATIVE_FLOOR * max(abs(v), abs(b), 1e-300)
            row[f"{name} vs {base} (%)"] = 100.0 * (v / b - 1.0) if meaningful and b != 0 else None
        rows.append(row)
    return rows


#: Display resolution of each unit: a value smaller than half of it is shown as "0" (it is 0
#: within rounding: e.g. Er of the CAM program against its own points, 3.9e-14 mm).  Sources: mm
#: 1e-6 (1 nm, the resolution of the trace CSV, ``TRACE_FORMAT``, and finer than any machine
#: measures); s 1e-6 (1 µs, 1/2000 of the 2 ms IPO cycle); mm/s, mm/s², mm/s³ 1e-6 (what
#: 1e-6 mm moved in 1 s); 1/mm 1e-9 (curvature of a 10⁹ mm radius: straight); rad 1e-9; ratio,
#: share 1e-9 and % 1e-7 (the same 1e-9, in percent).  Other units (counts, "") are not rounded.
UNIT_RESOLUTION = {"mm": 1e-6, "s": 1e-6, "mm/s": 1e-6, "mm/s²": 1e-6, "mm/s³": 1e-6, "1/mm": 1e-9,
                   "1/s": 1e-9, "rad": 1e-9, "ratio": 1e-9, "share": 1e-9, "%": 1e-7}


def format_value(value: Any, unit: str = "") -> str:
    """Table text of a value: 4 significant digits for floats, "0" for a float that is 0 within
    the display resolution of its ``unit`` (:data:`UNIT_RESOLUTION`; exact 0 only for other
    units), "–" for None or NaN, "yes"/"no" for booleans.  The one rule of every vcnc table
    (terminal, CSV-free views, HTML report)."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if value != value:
            return "–"
        if abs(value) < 0.5 * UNIT_RESOLUTION.get(unit, 0.0) or value == 0.0:
            return "0"
        return f"{value:.4g}"
    return str(value)


def cell_unit(row: Mapping[str, Any], column: str) -> str:
    """Unit of one cell: "%" for a change column (``... (%)``), else the row's ``"unit"`` (a
    comparison row), else the unit of the column's name (:func:`unit_of`)."""
    if column.endswith("(%)"):
        return "%"
    if "unit" in row and isinstance(row["unit"], str):
        return row["unit"]
    return unit_of(column)


def columns(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Union of the rows' keys, in first-seen order."""
    return list(dict.fromkeys(k for row in rows for k in row))


def rich_table(rows: Sequence[Mapping[str, Any]], title: str | None = None):
    """A ``rich.table.Table`` of the rows (print it with ``rich.console.Console().print``)."""
    table = Table(title=title)
    cols = columns(rows)
    for col in cols:
        table.add_column(col, justify="left" if col in ("metric", "unit") else "right")
    for row in rows:
        table.add_row(*(format_value(row.get(c), cell_unit(row, c)) for c in cols))
    return table


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Atomic JSON file of ``obj`` (through :func:`to_jsonable`; NaN written as null; missing
    folders are created)."""
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n", parents=True)


def write_csv(path: str | os.PathLike, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Atomic CSV file of the rows (header = :func:`columns`; None written as empty; missing
    folders are created)."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns(rows), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else v) for k, v in to_jsonable(dict(row)).items()})
    return atomic_write_text(path, buffer.getvalue(), parents=True)
