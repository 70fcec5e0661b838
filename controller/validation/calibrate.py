"""Fit machine keys to measured block times: programs + their logs + a base model -> fitted values.

    cases = [load_case("box_op2_front.NC", ["run10.shdr.txt", "run11.shdr.txt"], base)]
    cal = calibrate(cases, base, ["axes.*.max_accel_mm_s2", "controller.rapid_feed_mm_s"])
    cal.values, cal.sigma, cal.toml_text()

**Residuals.** For every program, the line groups of :mod:`controller.validation.compare` (the
lines every run of it shows): predicted minus measured seconds per group, the prediction of each
run with its overrides replayed and the median over the runs, against the median measured time.
Every group of every program is one residual, so a program weighs by the number of groups the
log resolves.

**Fit.** :func:`scipy.optimize.least_squares` (trust-region reflective, bounded) with the
``soft_l1`` robust loss, its scale ``f_scale`` the logs' sampling period (the median time
between observations, about 0.16 s on the Hurco): a group's measured time is uncertain by about
that much at each end, so larger residuals — typically time the model does not have at all, such
as a tool change before the machine-cycle events are modelled — are down-weighted instead of
dragging every key.  The keys are fitted as multiples of their base values (all of order 1); the
Jacobian is taken by finite differences with a relative step ``diff_step`` (each evaluation is one
simulation per program and override pattern, so the step must move the block times well above
the planner's discretisation; the line times are continuous, see
:class:`~controller.validation.lines.LineTimer`).

**Bounds.** ``KEY=LO:HI`` as given; otherwise the base value ÷ / × :data:`SEARCH_FACTOR` (a
search window, not a result: a value that ends on it is reported as ``at_bound``), narrowed to
what the machine model accepts (the loader's range for the key, found by asking it).

**Uncertainty.** One standard deviation from the Gauss–Newton approximation at the solution,
cov = s²·(JᵀJ)⁻¹ with s² = 2·cost/(m − n) (the robust loss's weighted residuals and Jacobian, as
least_squares returns them), assuming independent block residuals; ``inf`` when the block times do
not depend on a key.

A key with ``*`` in a table position (``axes.*.max_accel_mm_s2``) is one parameter for every
table it matches (the three axes), starting from their mean.
"""

from __future__ import annotations

import datetime as _dt
import math
import re
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from controller.errors import CncError, MachineConfigError
from controller.nc import MachineFrame, NcProgram, read_program
from controller.validation.compare import group_starts, predict, read_measured_runs
from controller.validation.lines import file_lines
from controller.validation.replay import BlockOverrides, apply_overrides, block_overrides, rapid_overrides
from controller.validation.shdr import LogError, MeasuredRun
from machine_models import MachineModel, machine_from_dict

#: Default search window: base ÷ SEARCH_FACTOR … base × SEARCH_FACTOR (narrowed to the model's range).
SEARCH_FACTOR = 10.0
#: Relative finite-difference step of the Jacobian (of the key's value).
DIFF_STEP = 1e-3
#: Least finite-difference step of a hold time (a ``cycle.*_s`` key), in IPO cycles: a hold is a
#: whole number of cycles (:func:`controller.ipo.setpoints.dwells` rounds it), so a step of a
#: fraction of a cycle changes the block times by 0 or 1 cycle (a zero or a wrong slope, and the
#: key is never moved); over 10 cycles the rounding is at most 1 cycle, 10 % of the step.
HOLD_STEP_CYCLES = 10
#: Simulations per program allowed by default (each least_squares evaluation is one per program).
MAX_EVALUATIONS = 60
#: Significant digits of a fitted value as written and reported.
DIGITS = 6
#: Bisection steps when narrowing a bound to the model's accepted range.
_RANGE_STEPS = 40

Progress = Callable[[int, str], None]


class CalibrationError(CncError):
    """A fit that cannot be set up (bad key, bounds, or inputs)."""


# --------------------------------------------------------------------------------------
# Keys and bounds
# --------------------------------------------------------------------------------------


def _flat(d: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


@dataclass(frozen=True, slots=True)
class FitKey:
    """One fitted parameter: the text given, the machine keys it sets, base value and bounds."""

    text: str
    keys: tuple[str, ...]
    base: float
    lower: float
    upper: float

    def overrides(self, value: float) -> list[str]:
        return [f"{k}={value!r}" for k in self.keys]


def _accepted(machine: MachineModel, keys: Sequence[str], value: float) -> bool:
    try:
        machine.with_overrides([f"{k}={value!r}" for k in keys])
    except MachineConfigError:
        return False
    return True


def _narrow(machine: MachineModel, keys: Sequence[str], base: float, bound: float) -> float:
    """The value nearest ``bound`` on the way from ``base`` that the model accepts (bisection)."""
    if _accepted(machine, keys, bound):
        return bound
    good, bad = base, bound
    for _ in range(_RANGE_STEPS):
        mid = math.sqrt(good * bad) if good > 0 and bad > 0 else 0.5 * (good + bad)
        good, bad = (mid, bad) if _accepted(machine, keys, mid) else (good, mid)
    return good


def parse_fit_keys(texts: Sequence[str], machine: MachineModel) -> list[FitKey]:
    """``KEY`` or ``KEY=LO:HI`` (comma lists allowed) -> FitKeys (see the module docstring).

    Raises
    ------
    CalibrationError
        Unknown key, a key that is not a number (integers, switches and names cannot be fitted
        by least squares), a base of 0 without bounds, bad or empty bounds.
    """
    flat = _flat(machine.to_dict())
    out: list[FitKey] = []
    for text in [t.strip() for item in texts for t in item.split(",") if t.strip()]:
        name, _, bounds = text.partition("=")
        name = name.strip()
        pattern = re.compile("^" + re.escape(name).replace(r"\*", r"[^.]+") + "$")
        keys = tuple(k for k in flat if pattern.match(k))
        if not keys:
            raise CalibrationError(f"--fit {text}: no key {name!r} in machine {machine.name!r} "
                                   f"(keys look like axes.x.max_accel_mm_s2, controller.rapid_feed_mm_s)")
        values = [flat[k] for k in keys]
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values) or \
                any(isinstance(v, int) for v in values):
            raise CalibrationError(f"--fit {text}: {', '.join(keys)} is not a continuous number "
                                   "(integers, switches and names cannot be fitted; try vcnc sweep)")
        base = float(np.mean(values))
        if bounds:
            try:
                lo_text, hi_text = bounds.split(":")
                lower, upper = float(lo_text), float(hi_text)
            except ValueError:
                raise CalibrationError(f"--fit {text}: bounds must be LO:HI, e.g. {name}=500:5000") from None
            if not lower < upper:
                raise CalibrationError(f"--fit {text}: LO must be below HI")
            for b in (lower, upper):
                if not _accepted(machine, keys, b):
                    raise CalibrationError(f"--fit {text}: the machine model does not accept {name} = {b!r}")
            base = min(max(base, lower), upper)
        else:
            if not base > 0:
                raise CalibrationError(f"--fit {text}: base value {base!r} is not positive; give bounds "
                                       f"{name}=LO:HI")
            lower = _narrow(machine, keys, base, base / SEARCH_FACTOR)
            upper = _narrow(machine, keys, base, base * SEARCH_FACTOR)
        out.append(FitKey(text, keys, base, lower, upper))
    if not out:
        raise CalibrationError("--fit: give at least one key")
    seen = [k for f in out for k in f.keys]
    if len(seen) != len(set(seen)):
        raise CalibrationError("--fit: a key is given twice")
    return out


# --------------------------------------------------------------------------------------
# Cases: a program and its measured runs
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class Case:
    """A program with its complete runs, ready to be predicted again and again."""

    program_file: str
    program: NcProgram
    n_lines: int
    runs: tuple[MeasuredRun, ...]
    group_start: np.ndarray
    measured_s: np.ndarray  # median measured seconds per group
    variants: tuple[tuple[NcProgram, BlockOverrides | None], ...]  # distinct replays
    run_variant: tuple[int, ...]  # variant of each run

    @property
    def name(self) -> str:
        return Path(self.program_file).name

    @property
    def measured_total_s(self) -> float:
        return float(np.median([r.total_s for r in self.runs]))

    @property
    def sample_period_s(self) -> float:
        return float(np.nanmedian([r.sample_period_s for r in self.runs]))

    def describe(self) -> str:
        """``box_op2_front.NC (run10.shdr.txt#1, run11.shdr.txt#1)``: the program and its runs."""
        return f"{self.name} ({', '.join(r.label for r in self.runs)})"


def load_case(program: str | Path, logs: Sequence[str | Path], machine: MachineModel, *, replay: bool = True,
              dialect: str | None = None) -> Case:
    """Read a program and its logs into a :class:`Case` (complete runs only).

    Raises
    ------
    LogError
        A log of another program, or no complete run.
    """
    text = file_lines(program)
    n_lines = len(text)
    prog = read_program(program, dialect=dialect, start_mm=tuple(machine.start_mm),
                        frame=MachineFrame.from_setup(machine.setup))
    runs = tuple(r for r in read_measured_runs(logs, str(program), n_lines) if r.complete)
    if not runs:
        raise LogError(", ".join(map(str, logs)), f"no complete run of {program} to fit")
    starts = group_starts(runs, n_lines)
    measured = np.median([np.add.reduceat(r.line_seconds(n_lines), starts) for r in runs], axis=0)
    variants: list[tuple[NcProgram, BlockOverrides | None]] = []
    keys: dict[Any, int] = {}
    which = []
    for r in runs:
        ov = block_overrides(prog, r) if replay else None
        key = "as written" if ov is None or ov.identity else ov.key()
        if key not in keys:
            keys[key] = len(variants)
            variants.append((prog if key == "as written" else apply_overrides(prog, ov), ov))
        which.append(keys[key])
    return Case(str(program), prog, n_lines, runs, starts, measured, tuple(variants), tuple(which))


def predicted_groups(case: Case, machine: MachineModel, progress: Callable[[str], None] | None = None) -> np.ndarray:
    """Median over the case's runs of the predicted seconds per group on ``machine``, (G,)."""
    per_variant = []
    machine_dict = machine.to_dict()
    for prog, ov in case.variants:
        extra = tuple(rapid_overrides(machine_dict, ov.rapid)) if ov is not None else ()
        pred = predict(prog, machine, case.n_lines, overrides=extra, progress=progress)
        per_variant.append(np.add.reduceat(pred.line_s, case.group_start))
    return np.median([per_variant[v] for v in case.run_variant], axis=0)


# --------------------------------------------------------------------------------------
# The fit
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class CaseResidual:
    """One program before and after the fit."""

    name: str
    runs: int
    groups: int
    measured_s: float
    predicted_before_s: float
    predicted_after_s: float
    block_rms_before_s: float
    block_rms_after_s: float

    @property
    def error_before_pct(self) -> float:
        return 100.0 * (self.predicted_before_s - self.measured_s) / self.measured_s

    @property
    def error_after_pct(self) -> float:
        return 100.0 * (self.predicted_after_s - self.measured_s) / self.measured_s


@dataclass(frozen=True, slots=True, eq=False)
class Calibration:
    """The fitted keys, their uncertainties and the residual per program."""

    base: MachineModel
    fitted: MachineModel
    keys: tuple[FitKey, ...]
    values: tuple[float, ...]
    sigma: tuple[float, ...]
    cases: tuple[CaseResidual, ...]
    described: tuple[str, ...]
    evaluations: int
    status: str
    f_scale_s: float

    def at_bound(self) -> tuple[bool, ...]:
        """For each key, whether the fitted value lies on its bound (within 1e-6 relative)."""
        return tuple(min(abs(v - k.lower), abs(v - k.upper)) <= 1e-6 * max(abs(v), 1e-300)
                     for k, v in zip(self.keys, self.values))

    def rows(self) -> list[dict[str, Any]]:
        """One dict per fitted key (for tables and JSON)."""
        return [{"key": k.text, "base": k.base, "fitted": v, "sigma": s, "lower": k.lower, "upper": k.upper,
                 "at_bound": b} for k, v, s, b in zip(self.keys, self.values, self.sigma, self.at_bound())]

    def note(self) -> str:
        """``fitted on <programs/runs>`` (the comment of every fitted value)."""
        return "fitted on " + "; ".join(self.described)

    def toml_text(self, base_text: str | None = None, also: dict[str, tuple[Any, str]] | None = None) -> str:
        """The fitted model as TOML: ``base_text`` (the base file) with each fitted value replaced and
        commented (``# fitted on … (±σ); was …``), or the base model's dump when no text is given;
        ``also`` = {dotted key: (value, comment)} sets further keys (the ``--set`` of the run)."""
        values: dict[str, tuple[Any, str]] = dict(also or {})
        for k, v, s in zip(self.keys, self.values, self.sigma):
            for key in k.keys:
                spread = f"±{s:.3g}" if math.isfinite(s) else "not determined by the block times"
                values[key] = (v, f"{self.note()} ({spread})")
        return fitted_toml(base_text if base_text is not None else self.base.to_toml(), values,
                           f"{self.base.name}; {self.note()}")


def _round(value: float) -> float:
    return float(f"{value:.{DIGITS}g}")


def _sigma(jac: np.ndarray, s2: float, scale: np.ndarray) -> tuple[float, ...]:
    """1-σ of each key from cov = s²·(JᵀJ)⁻¹; a key the residuals do not depend on (a zero column, or
    one the others explain: a rank-deficient JᵀJ) is ``inf`` and left out of the others' inverse."""
    n = jac.shape[1]
    sigma = np.full(n, math.inf)
    norms = np.linalg.norm(jac, axis=0)
    keep = np.flatnonzero(norms > np.finfo(float).eps * max(float(norms.max(initial=0.0)), 1e-300) * jac.shape[0])
    if keep.size:
        sub = jac[:, keep]
        if np.linalg.matrix_rank(sub) == keep.size:
            cov = np.linalg.inv(sub.T @ sub) * s2
            sigma[keep] = np.sqrt(np.maximum(np.diag(cov), 0.0)) * scale[keep]
    return tuple(float(v) for v in sigma)


def _is_hold_time(key: FitKey) -> bool:
    """A key of the ``[cycle]`` table in seconds: a hold of the set-point, whole IPO cycles."""
    return all(k.startswith("cycle.") and k.endswith("_s") for k in key.keys)


def calibrate(cases: Sequence[Case], base: MachineModel, fit: Sequence[str], *, max_evaluations: int = MAX_EVALUATIONS,
              diff_step: float = DIFF_STEP, progress: Progress | None = None) -> Calibration:
    """Fit the keys ``fit`` (``KEY`` or ``KEY=LO:HI``) to the cases' block times (module docstring).

    Parameters
    ----------
    cases : sequence of Case
        Programs with their runs (:func:`load_case`).
    base : MachineModel
        The starting model; every other key stays as it is.
    fit : sequence of str
        The keys to fit.
    max_evaluations : int
        Residual evaluations allowed (each is one simulation per program and override pattern).
    diff_step : float
        Relative finite-difference step of the Jacobian (of a hold time: at least
        :data:`HOLD_STEP_CYCLES` IPO cycles).
    progress : callable(evaluation, stage), optional
        Called as the simulations go.

    Raises
    ------
    CalibrationError, CncError
        Bad keys or bounds; a model the loader refuses.
    """
    keys = parse_fit_keys(fit, base)
    scale = np.array([k.base if k.base != 0 else max(abs(k.lower), abs(k.upper)) for k in keys])
    lower = np.array([k.lower for k in keys]) / scale
    upper = np.array([k.upper for k in keys]) / scale
    x0 = np.array([k.base for k in keys]) / scale
    periods = [c.sample_period_s for c in cases if math.isfinite(c.sample_period_s)]
    f_scale = float(np.median(periods)) if periods else 1.0
    cache: dict[bytes, np.ndarray] = {}
    count = [0]

    def model_at(u: np.ndarray) -> MachineModel:
        return base.with_overrides([o for k, x in zip(keys, u * scale) for o in k.overrides(float(x))])

    def residuals(u: np.ndarray) -> np.ndarray:
        token = np.asarray(u, dtype=float).tobytes()
        if token not in cache:
            count[0] += 1
            machine = model_at(u)
            parts = []
            for case in cases:
                say = (lambda stage, n=count[0], name=case.name: progress(n, f"{name}: {stage}")) if progress else None
                parts.append(predicted_groups(case, machine, say) - case.measured_s)
            cache[token] = np.concatenate(parts)
        return cache[token]

    before = residuals(x0)
    steps = np.array([max(diff_step, HOLD_STEP_CYCLES * base.ipo_cycle_s / s) if _is_hold_time(k) else diff_step
                      for k, s in zip(keys, scale)])
    result = least_squares(residuals, x0, bounds=(lower, upper), loss="soft_l1", f_scale=f_scale,
                           diff_step=steps, x_scale=np.ones_like(x0), max_nfev=max_evaluations, method="trf")
    values = tuple(_round(float(v)) for v in result.x * scale)
    u_final = np.array(values) / scale
    after = residuals(u_final)
    m, n = after.size, len(keys)
    sigma = _sigma(np.asarray(result.jac, dtype=float), 2.0 * float(result.cost) / max(m - n, 1), scale)
    fitted = model_at(u_final)
    residual_rows, offset = [], 0
    for case in cases:
        g = case.group_start.size
        b, a = before[offset:offset + g], after[offset:offset + g]
        offset += g
        residual_rows.append(CaseResidual(case.name, len(case.runs), g, case.measured_total_s,
                                          case.measured_total_s + float(b.sum()),
                                          case.measured_total_s + float(a.sum()),
                                          float(np.sqrt(np.mean(b ** 2))), float(np.sqrt(np.mean(a ** 2)))))
    return Calibration(base, fitted, tuple(keys), values, sigma, tuple(residual_rows),
                       tuple(c.describe() for c in cases), count[0], str(result.message), f_scale)


# --------------------------------------------------------------------------------------
# The TOML
# --------------------------------------------------------------------------------------

_HEADER = re.compile(r"^\s*\[([^\]]+)\]\s*(#.*)?$")
_KEY = re.compile(r"^(\s*)([A-Za-z0-9_-]+)(\s*=\s*)([^#]*?)(\s*)(#.*)?$")


def _toml_value(value: Any) -> str:
    """One TOML value (the machine files' subset: numbers, booleans, strings, lists of numbers)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        return text if any(c in text for c in ".ein") else text + ".0"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise CalibrationError(f"cannot write {value!r} to TOML")


def fitted_toml(text: str, values: dict[str, tuple[Any, str]], what: str) -> str:
    """``text`` (a machine TOML) with each dotted key of ``values`` set to its value and commented
    ``# <comment>; was <old value>: <old comment>``; a key that is not in the text is added under
    its table (the table at the end when missing).  A header comment names ``what`` was fitted.

    Raises
    ------
    CalibrationError
        The result does not read back to the values (a file vcnc cannot edit this way).
    """
    lines = text.splitlines()
    table = ""
    done: set[str] = set()
    for i, line in enumerate(lines):
        h = _HEADER.match(line)
        if h:
            table = h.group(1).strip()
            continue
        m = _KEY.match(line)
        if not m:
            continue
        dotted = f"{table}.{m.group(2)}" if table else m.group(2)
        if dotted in values and dotted not in done:
            value, comment = values[dotted]
            old = m.group(4).strip()
            old_comment = (m.group(6) or "").lstrip("#").strip()
            was = f"was {old}" + (f": {old_comment}" if old_comment else "")
            lines[i] = f"{m.group(1)}{m.group(2)}{m.group(3)}{_toml_value(value)}  # {comment}; {was}"
            done.add(dotted)
    for dotted, (value, comment) in values.items():
        if dotted in done:
            continue
        tbl, _, key = dotted.rpartition(".")
        entry = f"{key} = {_toml_value(value)}  # {comment}; was the default"
        at = next((i for i, line in enumerate(lines) if (h := _HEADER.match(line)) and h.group(1).strip() == tbl),
                  None)
        if at is None:
            lines += ["", f"[{tbl}]", entry]
        else:
            lines.insert(at + 1, entry)
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    head = [f"# Calibrated by `vcnc calibrate` ({stamp}) from {what}"]
    out = "\n".join(head + lines) + "\n"
    try:
        model = machine_from_dict(tomllib.loads(out), "<calibrated>")
    except (tomllib.TOMLDecodeError, MachineConfigError) as exc:
        raise CalibrationError(f"the calibrated model does not read back: {exc}") from None
    flat = _flat(model.to_dict())
    for dotted, (value, _) in values.items():
        got = flat.get(dotted)
        if (list(got) if isinstance(got, tuple) else got) != (list(value) if isinstance(value, tuple) else value):
            raise CalibrationError(f"writing {dotted}: reads back as {got!r}, not {value!r}")
    return out
