"""Study stage 1: ``--param`` texts + program + machine -> a validated :class:`Sweep` (its points).

A parameter is either a machine-model override key (``controller.lookahead_blocks``,
``axes.x.max_jerk_mm_s3``, ...: checked by the machine loader itself) or the pseudo-parameter
``compensation.tolerance`` (the program is compensated with that ε before it is simulated).
Everything is checked here, before any simulation runs: a bad name or value is a
:class:`~controller.errors.CncError` (exit code 2), never a failed point.

Values are typed after the machine file: a range on an integer key is rounded to integers
(a range whose rounded values repeat, ``controller.lookahead_blocks=1:2:3``, is an error: it
would run fewer points than asked for), an integer given for a float key becomes a float, so
that the same setting always has the same cache key and the same text in the tables.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import json
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controller import __version__
from controller.compensation.compensate import MIN_TOLERANCE_MM
from controller.compensation.program_splines import SUPPORTED, check_rewritable, find_spline_curves
from controller.errors import CncError, MachineConfigError
from controller.nc import read_program
from controller.planner import DEFAULT_STEP_MM
from machine_models import load_machine, machine_from_dict

#: The pseudo-parameter: compensate the program with this ε (mm) before simulating it.
TOLERANCE_PARAM = "compensation.tolerance"
PSEUDO_PARAMS = (TOLERANCE_PARAM,)
#: A full grid larger than this needs ``--samples`` (the grid is listed in memory).
MAX_GRID_POINTS = 1_000_000
#: Range values are rounded to this many significant digits (0.03, not 0.030000000000000002).
RANGE_DIGITS = 12

_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+(\.[A-Za-z0-9_-]+)+$")
_RANGE_RE = re.compile(r"^(?P<log>log:)?(?P<start>[^:,]+):(?P<stop>[^:,]+):(?P<count>[^:,]+)$")


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """One swept parameter.

    Attributes
    ----------
    name : str
        Machine override key (``controller.lookahead_blocks``) or ``compensation.tolerance``.
    values : tuple
        The values in sweep order (int, float, bool or str, typed after the machine file).
    spacing : str
        ``"list"`` (given value by value), ``"linear"`` or ``"log"`` (a range; the figures use a
        log axis for ``"log"``).
    text : str
        The ``--param`` text as given (for messages).
    """

    name: str
    values: tuple[Any, ...]
    spacing: str = "list"
    text: str = ""

    @property
    def log(self) -> bool:
        """Geometric spacing (``NAME=log:START:STOP:COUNT``)."""
        return self.spacing == "log"

    @property
    def numeric(self) -> bool:
        """Every value is a number (the figures then use a numeric axis)."""
        return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.values)


@dataclass(frozen=True, slots=True)
class Point:
    """One point of a sweep: one value per parameter, its place in the grid and its cache key.

    Attributes
    ----------
    index : int
        Position in the full grid (row-major: the first ``--param`` varies slowest); the rows
        of every table are sorted by it.
    values : tuple of (name, value)
        In ``--param`` order.
    key : str
        sha256 hex of what determines the result (see :func:`point_key`).
    """

    index: int
    values: tuple[tuple[str, Any], ...]
    key: str

    @property
    def params(self) -> dict[str, Any]:
        """``{name: value}`` in ``--param`` order."""
        return dict(self.values)

    @property
    def tolerance_mm(self) -> float | None:
        """The compensation ε of this point, mm (None: the program is simulated as it is)."""
        return self.params.get(TOLERANCE_PARAM)

    @property
    def overrides(self) -> tuple[str, ...]:
        """The machine-model overrides of this point (``KEY=VALUE``, as for ``--set``)."""
        return tuple(override_text(n, v) for n, v in self.values if n not in PSEUDO_PARAMS)

    def label(self) -> str:
        """Short text for figures: ``tolerance=0.01 lookahead_blocks=50``."""
        return label(self.values)


@dataclass(frozen=True, slots=True, eq=False)
class Sweep:
    """Everything a sweep needs, checked; shared read-only by every point.

    Attributes
    ----------
    program_file : str
        The program as named in messages and tables.
    program_bytes : bytes
        Its content (workers, even remote ones, never read the file).
    machine_arg : str
        The machine as given (``-m kx10`` or a TOML path), for the commands the CLI prints.
    overrides : tuple of str
        The fixed ``--set`` overrides of the base machine.
    machine_source : str
        Name of the base machine in messages (``kx10.toml``).
    machine : dict
        The base machine model (``-m`` with its ``--set`` overrides), ``MachineModel.to_dict()``.
    params : tuple of ParamSpec
    points : tuple of Point
        The points to run, in grid order (all of the grid, or the ``--samples`` drawn).
    grid_size : int
        Points of the full grid.
    samples, seed : int or None, int
        ``--samples`` and ``--seed`` as given.
    step_mm : float
        Planner grid step of every simulation, mm.
    code_fingerprint : str
        :func:`code_fingerprint` of the process that planned the sweep (in every cache key).
    """

    program_file: str
    program_bytes: bytes
    machine_arg: str
    overrides: tuple[str, ...]
    machine_source: str
    machine: dict
    params: tuple[ParamSpec, ...]
    points: tuple[Point, ...]
    grid_size: int
    samples: int | None
    seed: int
    step_mm: float
    code_fingerprint: str = ""

    @property
    def program_sha256(self) -> str:
        """sha256 (hex) of the program bytes."""
        return hashlib.sha256(self.program_bytes).hexdigest()


# --------------------------------------------------------------------------------------
# Values as text (override strings, tables, labels)
# --------------------------------------------------------------------------------------


def override_text(name: str, value: Any) -> str:
    """``KEY=VALUE`` with the value as TOML (``true``, ``10``, ``0.01``, ``"chord"``)."""
    if isinstance(value, bool):
        raw = "true" if value else "false"
    elif isinstance(value, (int, float)):
        raw = repr(value)
    else:
        raw = json.dumps(str(value))
    return f"{name}={raw}"


def short_names(names: list[str]) -> list[str]:
    """The shortest dotted tails that still tell the names apart (``lookahead_blocks``,
    ``x.max_jerk_mm_s3`` next to ``y.max_jerk_mm_s3``)."""
    parts = [n.split(".") for n in names]
    for k in range(1, max((len(p) for p in parts), default=1) + 1):
        tails = [".".join(p[-k:]) for p in parts]
        if len(set(tails)) == len(tails):
            return tails
    return list(names)


def label(values: tuple[tuple[str, Any], ...]) -> str:
    """Short name and value of each parameter: ``tolerance=0.01 lookahead_blocks=50``."""
    names = short_names([n for n, _ in values])
    return " ".join(f"{n}={format_value(v)}" for n, (_, v) in zip(names, values))


def format_value(value: Any) -> str:
    """Compact text of a parameter value (``0.01``, ``50``, ``chord``)."""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value).lower() if isinstance(value, bool) else str(value)


# --------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------


def parse_param(text: str) -> ParamSpec:
    """Read one ``--param`` text (syntax only; :func:`plan_sweep` types and checks the values).

    Forms: ``name=start:stop:count`` (linear, ``count`` values including both ends),
    ``name=log:start:stop:count`` (geometric spacing, start and stop > 0) and
    ``name=v1,v2,...`` (each value read as TOML: ``10``, ``0.5``, ``true``, ``chord``).

    Raises
    ------
    CncError
        No ``=``, a bad name, an empty list, a non-numeric range bound or a bad count.
    """
    name, sep, rhs = (part.strip() for part in text.partition("="))
    if not sep or not name or not rhs:
        raise CncError(f"--param {text!r}: expected NAME=START:STOP:COUNT or NAME=V1,V2,... "
                       "(e.g. controller.lookahead_blocks=10,50,100)")
    if not _NAME_RE.match(name):
        raise CncError(f"--param {text!r}: bad name {name!r}: expected a dotted machine-model key such as "
                       f"controller.lookahead_blocks, or {', '.join(PSEUDO_PARAMS)}")
    match = _RANGE_RE.match(rhs)
    if match is not None:
        return _parse_range(text, name, match)
    if ":" in rhs and "," not in rhs:
        raise CncError(f"--param {text!r}: a range is START:STOP:COUNT (or log:START:STOP:COUNT)")
    tokens = [t.strip() for t in rhs.split(",")]
    if any(not t for t in tokens):
        raise CncError(f"--param {text!r}: empty value in the list")
    return ParamSpec(name, tuple(_toml_value(t) for t in tokens), "list", text)


def _parse_range(text: str, name: str, match: re.Match) -> ParamSpec:
    log = bool(match["log"])
    try:
        start, stop = float(match["start"]), float(match["stop"])
    except ValueError:
        raise CncError(f"--param {text!r}: range bounds must be numbers") from None
    try:
        count = int(match["count"])
    except ValueError:
        raise CncError(f"--param {text!r}: COUNT must be an integer, got {match['count']!r}") from None
    if count < 1:
        raise CncError(f"--param {text!r}: COUNT must be at least 1, got {count}")
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise CncError(f"--param {text!r}: range bounds must be finite")
    if log and not (start > 0 and stop > 0):
        raise CncError(f"--param {text!r}: a log range needs START and STOP > 0")
    values = _spaced(start, stop, count, log)
    return ParamSpec(name, tuple(float(f"{v:.{RANGE_DIGITS}g}") for v in values), "log" if log else "linear", text)


def _spaced(start: float, stop: float, count: int, log: bool) -> list[float]:
    if count == 1:
        return [start]
    if log:
        ratio = math.log(stop / start)
        return [start * math.exp(ratio * i / (count - 1)) for i in range(count - 1)] + [stop]
    return [start + (stop - start) * i / (count - 1) for i in range(count - 1)] + [stop]


def _toml_value(token: str) -> Any:
    """A list item as TOML (number, bool, quoted string) or, failing that, a bare string."""
    try:
        doc = tomllib.loads(f"v = {token}")
    except tomllib.TOMLDecodeError:
        return token
    return doc["v"] if set(doc) == {"v"} else token


# --------------------------------------------------------------------------------------
# Typing and checking against the machine and the program
# --------------------------------------------------------------------------------------


def _lookup(machine: dict, name: str) -> Any:
    node: Any = machine
    for part in name.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _typed(spec: ParamSpec, machine: dict) -> ParamSpec:
    """Values typed like the machine file's value of the key (ints stay ints, floats floats)."""
    current = _lookup(machine, spec.name)
    values = spec.values
    if isinstance(current, int) and not isinstance(current, bool):
        if spec.spacing != "list":
            values = tuple(int(round(v)) for v in values)  # a range on an integer key
            if len(set(values)) < len(values):
                raise CncError(f"--param {spec.text!r}: {spec.name} is a whole number, and the {len(values)} values "
                               f"of the range round to {', '.join(map(str, values))}; ask for fewer points or list "
                               f"the values ({spec.name}=V1,V2,...)")
        else:
            values = tuple(int(v) if isinstance(v, float) and v.is_integer() else v for v in values)
    elif isinstance(current, float):
        values = tuple(float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in values)
    unique = tuple(dict.fromkeys(values))
    return ParamSpec(spec.name, unique, spec.spacing, spec.text)


def _check_machine_values(spec: ParamSpec, machine: dict, source: str) -> None:
    """Build the machine with each value alone: the loader names a bad key or value."""
    for value in spec.values:
        try:
            machine_from_dict(machine, source, [override_text(spec.name, value)])
        except MachineConfigError as exc:
            message = str(exc).replace("(from --set ", "(from --param ")
            raise CncError(f"--param {spec.text or spec.name}: {message}") from None


def _check_tolerances(spec: ParamSpec, program_file: Path) -> ParamSpec:
    """ε values are numbers ≥ the compensation's minimum, and the program has curves to compensate."""
    values = []
    for v in spec.values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= MIN_TOLERANCE_MM:
            raise CncError(f"--param {spec.text}: {TOLERANCE_PARAM} values must be numbers of at least "
                           f"{MIN_TOLERANCE_MM:g} mm, got {v!r}")
        values.append(float(v))
    program = read_program(program_file)
    curves = [c for c in find_spline_curves(program.blocks) if c.kind in SUPPORTED]
    if not curves:
        raise CncError(f"--param {spec.text}: {program.file} has no BSPLINE or CSPLINE blocks: "
                       f"{TOLERANCE_PARAM} only applies to spline programs")
    for c in curves:
        check_rewritable(program.blocks, c, program.file)
    return ParamSpec(spec.name, tuple(dict.fromkeys(values)), spec.spacing, spec.text)


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """sha256 of vcnc's own source: every ``.py`` and ``.toml`` file of ``controller`` and
    ``machine_models``, by relative path and content (computed once per process).

    Part of every cache key next to the version: in a development checkout the version stays
    ``0.1.0`` while the planner changes, and a cached point must never outlive the code that
    computed it.  Workers compare it with the sweep's, so a Dask worker running other code
    cannot mix its numbers into the table.
    """
    digest = hashlib.sha256()
    for package in ("controller", "machine_models"):
        root = Path(importlib.import_module(package).__file__).parent
        for path in sorted(root.rglob("*")):
            if path.suffix in (".py", ".toml") and "__pycache__" not in path.parts and path.is_file():
                digest.update(path.relative_to(root.parent).as_posix().encode() + b"\0")
                digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def point_key(program_sha256: str, machine: dict, values: dict[str, Any], step_mm: float,
              code: str = "") -> str:
    """The cache key of a point: sha256 of the program bytes' hash, the base machine model dict,
    the point's parameters (sorted by name), the planner step, the vcnc version and ``code``
    (:func:`code_fingerprint`)."""
    doc = {"program_sha256": program_sha256, "machine": machine, "parameters": dict(sorted(values.items())),
           "step_mm": step_mm, "vcnc_version": __version__, "code": code}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def plan_sweep(program: str | Path, machine: str | Path = "kx10", params: tuple = (), *,
               overrides: tuple[str, ...] = (), samples: int | None = None, seed: int = 0,
               step_mm: float | None = None) -> Sweep:
    """Check a sweep and list its points (no simulation runs here).

    Parameters
    ----------
    program : path
        The NC program (read and parsed here, so a bad program fails before any work).
    machine : name or path
        Machine model; ``overrides`` (``--set``) make the base model every point starts from.
    params : sequence of str or ParamSpec
        The swept parameters (``--param`` texts).
    samples : int, optional
        Draw this many distinct points of the full grid (seeded, uniform without replacement)
        instead of running all of it.
    seed : int
        Seed of the draw (``numpy.random.default_rng``).
    step_mm : float, optional
        Planner grid step (default: that of ``simulate``).

    Raises
    ------
    CncError
        Unreadable or bad program, bad machine, bad parameter name or value (named), a
        parameter given twice or both swept and ``--set``, ``compensation.tolerance`` on a
        program without BSPLINE/CSPLINE, a grid too large without ``--samples``.
    """
    path = Path(program)
    if not path.is_file():
        raise CncError(f"{program}: no such file")
    if not params:
        raise CncError("give at least one --param NAME=START:STOP:COUNT or NAME=V1,V2,...")
    program_bytes = path.read_bytes()
    read_program(path)  # a bad program is exit 2 before any work
    base = load_machine(machine, overrides)
    base_dict, source = base.to_dict(), Path(base.source).name
    specs = [p if isinstance(p, ParamSpec) else parse_param(p) for p in params]
    _check_names(specs, overrides)
    typed = []
    for spec in specs:
        if spec.name == TOLERANCE_PARAM:
            typed.append(_check_tolerances(spec, path))
        else:
            spec = _typed(spec, base_dict)
            _check_machine_values(spec, base_dict, source)
            typed.append(spec)
    step = DEFAULT_STEP_MM if step_mm is None else float(step_mm)
    if samples is not None and samples < 1:
        raise CncError(f"--samples {samples}: must be at least 1")
    indices, grid_size = _chosen_indices([len(s.values) for s in typed], samples, seed)
    sha, code = hashlib.sha256(program_bytes).hexdigest(), code_fingerprint()
    points = []
    for index in indices:
        values = tuple((s.name, s.values[i]) for s, i in zip(typed, _unravel(index, typed)))
        points.append(Point(index, values, point_key(sha, base_dict, dict(values), step, code)))
    return Sweep(str(program), program_bytes, str(machine), tuple(overrides), source, base_dict, tuple(typed),
                 tuple(points), grid_size, samples, seed, step, code)


def _check_names(specs: list[ParamSpec], overrides: tuple[str, ...]) -> None:
    seen: set[str] = set()
    fixed = {o.partition("=")[0].strip() for o in overrides}
    for spec in specs:
        if spec.name in seen:
            raise CncError(f"--param {spec.text}: {spec.name} is swept twice")
        if spec.name in fixed:
            raise CncError(f"--param {spec.text}: {spec.name} is also fixed with --set; keep one of them")
        seen.add(spec.name)


def _unravel(index: int, specs: list[ParamSpec]) -> list[int]:
    """Grid index -> one value index per parameter (row-major: the first parameter varies slowest)."""
    out = []
    for spec in reversed(specs):
        index, i = divmod(index, len(spec.values))
        out.append(i)
    return out[::-1]


def _chosen_indices(sizes: list[int], samples: int | None, seed: int) -> tuple[list[int], int]:
    grid_size = math.prod(sizes)
    if samples is None or samples >= grid_size:
        if grid_size > MAX_GRID_POINTS:
            raise CncError(f"the full grid has {grid_size} points (more than {MAX_GRID_POINTS}): "
                           "use --samples N to draw some of them")
        return list(range(grid_size)), grid_size
    rng = np.random.default_rng(seed)
    drawn = rng.choice(grid_size, size=samples, replace=False)
    return sorted(int(i) for i in drawn), grid_size


__all__ = ["MAX_GRID_POINTS", "PSEUDO_PARAMS", "TOLERANCE_PARAM", "ParamSpec", "Point", "Sweep", "format_value", "label",
           "code_fingerprint", "override_text", "parse_param", "plan_sweep", "point_key", "short_names"]
