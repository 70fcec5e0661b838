"""Strict TOML table reader and writer for machine files (Klipper ``ConfigWrapper`` style).

:class:`Table` reads each value by type and bounds and rejects unknown keys with a
"did you mean" suggestion (:func:`did_you_mean`); :func:`dump_toml` writes the subset of
TOML the machine files use.  Errors raise :class:`~controller.errors.MachineConfigError`.
"""

from __future__ import annotations

import builtins
import dataclasses
import difflib
import math
from collections.abc import Mapping, Sequence
from typing import Any

from controller.errors import MachineConfigError

_MISSING: Any = dataclasses.MISSING
_ABSENT: Any = type("_Absent", (), {"__repr__": lambda self: "<absent>"})()

# --------------------------------------------------------------------------------------
# Strict table reader
# --------------------------------------------------------------------------------------


class Table:
    """Strict reader of one TOML table (Klipper ``ConfigWrapper`` style).

    Every getter records the key as known; :meth:`finish` then rejects any key that was
    never asked for.  Errors name the file, ``[table] key = value`` and the rule broken,
    and mention the ``--set`` override a bad value came from.

    Parameters
    ----------
    data : Mapping
        The parsed TOML table.
    source : str
        File name shown in messages.
    name : str
        Dotted table name (``"axes.x"``); ``""`` for the top level.
    origins : Mapping[str, str], optional
        Dotted key -> override text, for keys set by ``--set``.
    absent : bool, keyword-only
        The table stands in for a missing one: getters return a placeholder, and the
        parent reports the table as missing.
    parent : Table, optional, keyword-only
        The enclosing table (set by :meth:`table`); missing keys are reported by the root.
    """

    __slots__ = ("_data", "_source", "_name", "_origins", "_known", "_missing", "_absent", "_root")

    def __init__(
        self,
        data: Mapping[str, Any],
        source: builtins.str,
        name: builtins.str = "",
        origins: Mapping[builtins.str, builtins.str] | None = None,
        *,
        absent: builtins.bool = False,
        parent: Table | None = None,
    ):
        self._data = data
        self._source = source
        self._name = name
        self._origins = dict(origins or {})
        self._known: list[builtins.str] = []
        # Missing required keys are collected in the root table and reported by its
        # finish(), after every unknown key: a typo then reads "max_acel_mm_s2: unknown
        # key (did you mean 'max_accel_mm_s2'?)" rather than "max_accel_mm_s2: missing".
        self._root = parent is None
        self._missing: list[MachineConfigError] = [] if parent is None else parent._missing
        self._absent = absent  # stands in for a missing table; its parent reports it

    @property
    def name(self) -> builtins.str:
        """Dotted table name, ``""`` at the top level."""
        return self._name

    # -- errors -------------------------------------------------------------------------

    def _path(self, key: builtins.str) -> builtins.str:
        return f"{self._name}.{key}" if self._name else key

    def _override_note(self, prefix: builtins.str) -> builtins.str:
        texts = [
            text
            for key, text in self._origins.items()
            if not prefix or key == prefix or key.startswith(prefix + ".")
        ]
        return f" (from --set {', '.join(texts)})" if texts else ""

    def error(
        self, key: builtins.str, message: builtins.str, value: Any = _MISSING
    ) -> MachineConfigError:
        """A :class:`MachineConfigError` for ``key`` of this table (to be raised by the caller)."""
        where = f"[{self._name}] {key}" if self._name else key
        shown = "" if value is _MISSING else f" = {_show(value)}"
        note = self._override_note(self._path(key))
        err = MachineConfigError(f"{self._source}: {where}{shown}{note}: {message}")
        err.source = self._source  # type: ignore[attr-defined]
        err.where = where  # type: ignore[attr-defined]
        return err

    def construct(self, cls: type, **values: Any) -> Any:
        """``cls(**values)``, with cross-field errors of ``__post_init__`` located in this table.

        Call after :meth:`finish`.  If a required value is missing (a placeholder), nothing
        is built and the placeholder is returned: the root's :meth:`finish` reports it.
        """
        if any(v is _ABSENT for v in values.values()):
            return _ABSENT
        try:
            return cls(**values)
        except MachineConfigError as exc:
            where = f"[{self._name}] " if self._name else ""
            note = self._override_note(self._name).replace(" (from --set", " (with --set", 1)
            err = MachineConfigError(f"{self._source}: {where}{exc}{note}")
            err.source = self._source  # type: ignore[attr-defined]
            err.where = self._name  # type: ignore[attr-defined]
            raise err from None

    # -- getters ------------------------------------------------------------------------

    def _get(self, key: builtins.str, default: Any, expected: builtins.str) -> Any:
        """Raw value; ``_MISSING`` if absent with a default, ``_ABSENT`` if required and absent."""
        if key not in self._known:
            self._known.append(key)
        if key in self._data:
            return self._data[key]
        if default is not _MISSING:
            return _MISSING
        if not self._absent:
            self._missing.append(self.error(key, f"missing required key ({expected})"))
        return _ABSENT

    def float(
        self,
        key: builtins.str,
        default: Any = _MISSING,
        *,
        minval: builtins.float | None = None,
        maxval: builtins.float | None = None,
        above: builtins.float | None = None,
        below: builtins.float | None = None,
    ) -> builtins.float:
        """A finite number (TOML integer or float) within the given bounds.

        ``minval``/``maxval`` are inclusive, ``above``/``below`` exclusive.  An absent key
        gives ``default``; without a default the key is required, and an absent one gives
        a placeholder that the root table's :meth:`finish` reports (same for all getters).
        """
        rule = _range_text(minval, maxval, above, below)
        value = self._get(key, default, f"a number{', ' + rule if rule else ''}")
        if value is _MISSING:
            return default
        if value is _ABSENT:
            return _ABSENT
        if not _is_number(value):
            raise self.error(key, f"must be a number, got {_kind(value)}", value)
        try:
            number = builtins.float(value)
        except OverflowError:
            raise self.error(key, "is too large for a floating-point number", value) from None
        if not math.isfinite(number):
            raise self.error(key, "must be a finite number", value)
        self._check_range(key, value, number, minval, maxval, above, below)
        return number

    def int(
        self,
        key: builtins.str,
        default: Any = _MISSING,
        *,
        minval: builtins.int | None = None,
        maxval: builtins.int | None = None,
    ) -> builtins.int:
        """A TOML integer (not a float, not a boolean) within ``minval..maxval`` (inclusive)."""
        rule = _range_text(minval, maxval, None, None)
        value = self._get(key, default, f"an integer{', ' + rule if rule else ''}")
        if value is _MISSING:
            return default
        if value is _ABSENT:
            return _ABSENT
        if isinstance(value, builtins.bool) or not isinstance(value, builtins.int):
            raise self.error(key, f"must be an integer, got {_kind(value)}", value)
        self._check_range(key, value, value, minval, maxval, None, None)
        return value

    def bool(self, key: builtins.str, default: Any = _MISSING) -> builtins.bool:
        """A TOML boolean (``true`` / ``false``)."""
        value = self._get(key, default, "true or false")
        if value is _MISSING:
            return default
        if value is _ABSENT:
            return _ABSENT
        if not isinstance(value, builtins.bool):
            raise self.error(key, f"must be true or false, got {_kind(value)}", value)
        return value

    def str(self, key: builtins.str, default: Any = _MISSING) -> builtins.str:
        """A non-empty TOML string."""
        value = self._get(key, default, "a string")
        if value is _MISSING:
            return default
        if value is _ABSENT:
            return _ABSENT
        if not isinstance(value, builtins.str):
            raise self.error(key, f"must be a string, got {_kind(value)}", value)
        if not value.strip() and default is _MISSING:
            raise self.error(key, "must not be empty", value)
        return value

    def choice(
        self, key: builtins.str, choices: Sequence[builtins.str], default: Any = _MISSING
    ) -> builtins.str:
        """One of ``choices`` (a string)."""
        allowed = ", ".join(repr(c) for c in choices)
        value = self._get(key, default, f"one of {allowed}")
        if value is _MISSING:
            return default
        if value is _ABSENT:
            return _ABSENT
        if not isinstance(value, builtins.str):
            raise self.error(key, f"must be one of {allowed}, got {_kind(value)}", value)
        if value not in choices:
            raise self.error(key, f"must be one of {allowed}{did_you_mean(value, choices)}", value)
        return value

    def floats(
        self, key: builtins.str, count: builtins.int, default: Any = _MISSING
    ) -> tuple[builtins.float, ...]:
        """An array of exactly ``count`` finite numbers."""
        value = self._get(key, default, f"an array of {count} numbers")
        if value is _MISSING:
            return tuple(default)
        if value is _ABSENT:
            return _ABSENT
        ok = isinstance(value, list) and len(value) == count
        ok = ok and all(_is_number(v) for v in value)
        try:
            numbers = tuple(builtins.float(v) for v in value) if ok else ()
        except OverflowError:
            ok = False
        if not ok or not all(math.isfinite(v) for v in numbers):
            raise self.error(key, f"must be an array of {count} finite numbers", value)
        return numbers

    def table(self, key: builtins.str) -> Table:
        """The required sub-table ``[name.key]`` as a new :class:`Table`."""
        path = self._path(key)
        value = self._get(key, _MISSING, f"table [{path}]")
        if value is _ABSENT:
            return Table({}, self._source, path, self._origins, absent=True, parent=self)
        if not isinstance(value, Mapping):
            raise self.error(key, f"must be a table [{path}], got {_kind(value)}", value)
        return Table(value, self._source, path, self._origins, parent=self)

    def optional_table(self, key: builtins.str) -> Table:
        """The sub-table ``[name.key]`` if the file has it, else an empty one (every getter
        then returns its default)."""
        if key not in self._data:
            self._known.append(key)
            return Table({}, self._source, self._path(key), self._origins, parent=self)
        return self.table(key)

    def keys(self) -> tuple[builtins.str, ...]:
        """The keys this table has (for tables whose keys are names, like ``[work_offsets]``)."""
        return tuple(self._data)

    def finish(self) -> None:
        """Reject any key of this table that no getter asked for.

        The root table (the one made without ``parent``) then also reports the first
        missing required key of itself or of any sub-table; finish sub-tables first.
        """
        if self._absent:
            return
        for key in self._data:
            if key not in self._known:
                hint = did_you_mean(key, self._known)
                if not hint:
                    hint = f" (known keys: {', '.join(self._known)})"
                raise self.error(key, f"unknown key{hint}")
        if self._root and self._missing:
            raise self._missing[0]

    def _check_range(
        self,
        key: builtins.str,
        shown: Any,
        number: builtins.float,
        minval: builtins.float | None,
        maxval: builtins.float | None,
        above: builtins.float | None,
        below: builtins.float | None,
    ) -> None:
        ok = (
            (minval is None or number >= minval)
            and (maxval is None or number <= maxval)
            and (above is None or number > above)
            and (below is None or number < below)
        )
        if not ok:
            raise self.error(key, f"must be {_range_text(minval, maxval, above, below)}", shown)


def _range_text(
    minval: float | None, maxval: float | None, above: float | None, below: float | None
) -> str:
    """Human wording of a range, e.g. ``between 1 and 10000`` or ``above 0 and at most 1.2``."""
    if minval is not None and maxval is not None:
        return f"between {_num(minval)} and {_num(maxval)}"
    parts = []
    if minval is not None:
        parts.append(f"at least {_num(minval)}")
    if above is not None:
        parts.append(f"above {_num(above)}")
    if maxval is not None:
        parts.append(f"at most {_num(maxval)}")
    if below is not None:
        parts.append(f"below {_num(below)}")
    return " and ".join(parts)


def _is_number(value: Any) -> bool:
    """A TOML integer or float (a boolean is not a number here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _num(x: float) -> str:
    return repr(x) if isinstance(x, float) and not x.is_integer() else f"{x:g}"


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a float"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, Mapping):
        return "a table"
    return f"a {type(value).__name__}"


def _show(value: Any) -> str:
    """A value in TOML spelling, shortened for messages."""
    if isinstance(value, Mapping):
        return "{...}"
    text = _toml_value(value)
    return text if len(text) <= 60 else text[:57] + "..."


def did_you_mean(word: str, candidates: Sequence[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``candidates`` to ``word``, or ``""``."""
    close = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


# --------------------------------------------------------------------------------------
# Writing TOML (the subset the machine files use)
# --------------------------------------------------------------------------------------


def _toml_string(text: str) -> str:
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return _toml_string(str(value))


def dump_toml(data: Mapping[str, Any]) -> str:
    """Write nested dicts of strings, numbers, booleans and arrays as TOML text.

    Parameters
    ----------
    data : Mapping
        E.g. :meth:`MachineModel.to_dict`; sub-dicts become ``[table]`` headers.

    Returns
    -------
    str
        TOML text that ``tomllib.loads`` reads back to ``data``.
    """
    lines: list[str] = []
    _emit_table(lines, data, "")
    return "\n".join(lines).lstrip("\n") + "\n"


def _emit_table(lines: list[str], table: Mapping[str, Any], prefix: str) -> None:
    scalars = [(k, v) for k, v in table.items() if not isinstance(v, Mapping)]
    tables = [(k, v) for k, v in table.items() if isinstance(v, Mapping)]
    if prefix and (scalars or not tables):
        lines.append(f"\n[{prefix}]")
    lines.extend(f"{k} = {_toml_value(v)}" for k, v in scalars)
    for key, sub in tables:
        _emit_table(lines, sub, f"{prefix}.{key}" if prefix else key)
