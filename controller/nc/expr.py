"""Arithmetic expressions in NC words: Sinumerik ``(R1+2)*SIN(30)``, ISO ``[#1*2]``.

One small precedence-climbing parser evaluates an expression directly from the
(upper-cased) line text, starting at a column, and returns the value and the
column where it stopped.  Both families share it:

* Sinumerik: parentheses, ``+ - * /``, ``DIV`` (integer division), ``MOD``,
  comparisons ``== <> < > <= >=``, ``AND OR XOR NOT``, functions
  ``SIN COS TAN ASIN ACOS ATAN2 SQRT ABS POT TRUNC ROUND LN EXP MINVAL MAXVAL``,
  R parameters ``R1``/``R[1]`` and user variables (``DEF REAL X``).
* ISO (LinuxCNC, Fanuc): brackets ``[ ]``, ``#1``, ``#<name>``, ``#[expr]``,
  ``**``, ``MOD``, ``EQ NE GT GE LT LE AND OR XOR``, functions with bracketed
  arguments ``SIN[30]``, ``ATAN[1]/[2]``, ``FIX FUP ROUND EXISTS``.

Angles are in degrees (as all three controllers define them).  Names are
resolved through a ``lookup(name, column) -> float`` callback supplied by the
interpreter; errors raise :class:`ExprError` with the column of the offending
token, which the interpreter turns into an :class:`~controller.errors.NcProgramError`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable

#: Largest magnitude of a number written in an NC program (program units): an estimate of the
#: NC languages' value range (Sinumerik and Fanuc take at most 8 to 10 digits before the decimal
#: point, a thousand times any machine's travel in mm); a longer number is a located error, so a
#: 5,000,000-digit X word never becomes inf.  Computed values are only required to be finite.
MAX_NUMBER = 1e9
_NUMBER = re.compile(r"(?:\d+\.?\d*|\.\d+)(?:E[-+]?\d+)?")
_NUMBER_NO_EXP = re.compile(r"\d+\.?\d*|\.\d+")
_NAME = re.compile(r"[A-Z_$][A-Z0-9_$]*")
_SPACE = re.compile(r"[ \t]*")


class ExprError(Exception):
    """Bad expression at ``column`` (0-based index into the line)."""

    def __init__(self, message: str, column: int, word: str = ""):
        super().__init__(message)
        self.message = message
        self.column = column
        self.word = word


def _deg(f: Callable[[float], float]) -> Callable[[float], float]:
    return lambda x: f(math.radians(x))


def _arc_deg(f: Callable[[float], float]) -> Callable[[float], float]:
    return lambda x: math.degrees(f(x))


def _round_half_away(x: float) -> float:
    return float(math.floor(abs(x) + 0.5)) * (1.0 if x >= 0 else -1.0)


# name -> (number of arguments, function)
FUNCTIONS: dict[str, tuple[int, Callable[..., float]]] = {
    "SIN": (1, _deg(math.sin)),
    "COS": (1, _deg(math.cos)),
    "TAN": (1, _deg(math.tan)),
    "ASIN": (1, _arc_deg(math.asin)),
    "ACOS": (1, _arc_deg(math.acos)),
    "ATAN2": (2, lambda y, x: math.degrees(math.atan2(y, x))),
    "SQRT": (1, math.sqrt),
    "ABS": (1, abs),
    "POT": (1, lambda x: x * x),
    "TRUNC": (1, lambda x: float(math.trunc(x))),
    "ROUND": (1, _round_half_away),
    "ROUNDUP": (1, lambda x: float(math.ceil(x)) if x >= 0 else float(math.floor(x))),
    "FIX": (1, lambda x: float(math.floor(x))),
    "FUP": (1, lambda x: float(math.ceil(x))),
    "LN": (1, math.log),
    "EXP": (1, math.exp),
    "MINVAL": (2, min),
    "MAXVAL": (2, max),
}

# ISO keyword operators and Sinumerik word operators, by precedence level.
_OR_OPS = {"OR": lambda a, b: float(bool(a) or bool(b)), "XOR": lambda a, b: float(bool(a) != bool(b))}
_AND_OPS = {"AND": lambda a, b: float(bool(a) and bool(b))}
_CMP_OPS = {
    "==": lambda a, b: float(a == b), "EQ": lambda a, b: float(a == b),
    "<>": lambda a, b: float(a != b), "NE": lambda a, b: float(a != b),
    "<": lambda a, b: float(a < b), "LT": lambda a, b: float(a < b),
    ">": lambda a, b: float(a > b), "GT": lambda a, b: float(a > b),
    "<=": lambda a, b: float(a <= b), "LE": lambda a, b: float(a <= b),
    ">=": lambda a, b: float(a >= b), "GE": lambda a, b: float(a >= b),
}


def _int_div(a: float, b: float) -> float:
    return float(math.trunc(a / b))


def _mod(a: float, b: float) -> float:
    return math.fmod(a, b)


_MUL_OPS = {"*": lambda a, b: a * b, "/": lambda a, b: a / b, "DIV": _int_div, "MOD": _mod}
_ADD_OPS = {"+": lambda a, b: a + b, "-": lambda a, b: a - b}

#: Binary operators -> (precedence level, function): OR XOR < AND < comparisons < + - < * / DIV MOD
#: (``**`` binds tighter still, after the unary operators: ``Evaluator._power``).
_BINARY = {op: (level, fn) for level, table in enumerate((_OR_OPS, _AND_OPS, _CMP_OPS, _ADD_OPS, _MUL_OPS), start=1)
           for op, fn in table.items()}

_SYMBOL_OPS = ("**", "==", "<>", "<=", ">=", "<", ">", "+", "-", "*", "/")
_SYMBOL = re.compile("|".join(re.escape(op) for op in _SYMBOL_OPS))  # longest first, as listed


def number_value(text: str, column: int) -> float:
    """The value of the number ``text`` at ``column`` (0-based), checked against :data:`MAX_NUMBER`."""
    value = float(text)
    if not abs(value) < MAX_NUMBER:
        shown = text if len(text) <= 24 else f"{text[:12]}...{text[-6:]} ({len(text)} characters)"
        raise ExprError(f"number {shown} is out of range (at most {MAX_NUMBER:.0e} in magnitude)", column,
                        text[:40])
    return value


class Evaluator:
    """Evaluate one expression from ``text`` (upper-cased line) at ``pos``.

    ``iso`` selects ISO syntax (``[ ]`` grouping and ``#`` parameters) instead of
    Sinumerik's ``( )`` grouping and named variables.  ``lookup(name, col)``
    returns a variable's value (Sinumerik names, ``#`` parameters as ``"#5"``
    or ``"#<NAME>"``).
    """

    __slots__ = ("text", "pos", "iso", "lookup")

    def __init__(self, text: str, pos: int, iso: bool, lookup: Callable[[str, int], float]):
        self.text = text
        self.pos = pos
        self.iso = iso
        self.lookup = lookup

    # -- scanning helpers --------------------------------------------------
    def _skip(self) -> None:
        self.pos = _SPACE.match(self.text, self.pos).end()

    def _peek_word(self) -> str:
        m = _NAME.match(self.text, self.pos)
        return m.group(0) if m else ""

    def _peek_symbol(self) -> str:
        m = _SYMBOL.match(self.text, self.pos)
        return m.group(0) if m else ""

    def _error(self, message: str, pos: int | None = None, word: str = "") -> ExprError:
        p = self.pos if pos is None else pos
        if not word:
            m = re.compile(r"\S+").match(self.text, p)
            word = m.group(0) if m else ""
        return ExprError(message, p, word)

    # -- grammar -----------------------------------------------------------
    def parse(self) -> float:
        value = self._expr()
        self._skip()
        return value

    def _expr(self, min_level: int = 1) -> float:
        """A binary expression whose operators bind at least as tightly as ``min_level``
        (:data:`_BINARY`: precedence climbing, left-associative, both sides always evaluated)."""
        left = self._power()
        while True:
            self._skip()
            op = self._peek_symbol() or self._peek_word()
            entry = _BINARY.get(op)
            if entry is None or entry[0] < min_level:
                return left
            level, fn = entry
            start = self.pos
            self.pos += len(op)
            right = self._expr(level + 1)
            try:
                left = fn(left, right)
            except (ZeroDivisionError, ValueError, OverflowError) as exc:
                raise self._error(f"cannot evaluate '{op}': {exc}", start, op) from None

    def _power(self) -> float:
        base = self._unary()
        self._skip()
        if self.text.startswith("**", self.pos):
            start = self.pos
            self.pos += 2
            exponent = self._power()
            try:
                return float(base**exponent)
            except (ZeroDivisionError, OverflowError, TypeError) as exc:
                raise self._error(f"cannot evaluate '**': {exc}", start, "**") from None
        return base

    def _unary(self) -> float:
        self._skip()
        ch = self.text[self.pos : self.pos + 1]
        if ch == "-":
            self.pos += 1
            return -self._unary()
        if ch == "+":
            self.pos += 1
            return self._unary()
        if self._peek_word() == "NOT":
            self.pos += 3
            return float(not self._unary())
        return self._atom()

    def _atom(self) -> float:
        self._skip()
        text, pos = self.text, self.pos
        if pos >= len(text):
            raise self._error("expression expected", pos, " ")
        ch = text[pos]
        open_ch, close_ch = ("[", "]") if self.iso else ("(", ")")
        if ch == open_ch:
            self.pos += 1
            value = self._expr()
            self._expect(close_ch)
            return value
        if ch.isdigit() or ch == ".":
            m = (_NUMBER_NO_EXP if self.iso else _NUMBER).match(text, pos)
            if not m:
                raise self._error("bad number", pos)
            self.pos = m.end()
            return number_value(m.group(0), pos)
        if ch == "#" and self.iso:
            return self._parameter()
        m = _NAME.match(text, pos)
        if not m:
            raise self._error(f"unexpected '{ch}' in expression", pos, ch)
        name = m.group(0)
        self.pos = m.end()
        if name in FUNCTIONS or name == "ATAN" or name == "EXISTS":
            return self._function(name, pos)
        if not self.iso and name == "R" and text.startswith("[", self.pos):
            self.pos += 1
            index = self._expr()
            self._expect("]")
            return self.lookup(f"R{int(index)}", pos)
        return self.lookup(name, pos)

    def _parameter(self) -> float:
        start = self.pos
        self.pos += 1  # '#'
        text = self.text
        if text.startswith("<", self.pos):
            end = text.find(">", self.pos)
            if end < 0:
                raise self._error("unterminated '#<name>'", start)
            name = "#<" + text[self.pos + 1 : end].replace(" ", "") + ">"
            self.pos = end + 1
            return self.lookup(name, start)
        index = self._atom()  # '#5', '##1', '#[1+2]'
        if index != int(index) or index < 0:
            raise self._error(f"parameter number must be a whole number, not {index:g}", start)
        return self.lookup(f"#{int(index)}", start)

    def _function(self, name: str, start: int) -> float:
        self._skip()
        if self.iso:
            if name == "EXISTS":
                self._expect("[")
                self._skip()
                try:
                    self._parameter()
                    found = 1.0
                except ExprError:
                    found = 0.0
                self._skip()
                self._expect("]")
                return found
            self._expect("[")
            arg = self._expr()
            self._expect("]")
            if name == "ATAN":  # ATAN[y]/[x]
                self._skip()
                self._expect("/")
                self._skip()
                self._expect("[")
                x = self._expr()
                self._expect("]")
                return math.degrees(math.atan2(arg, x))
            args = [arg]
        else:
            if name == "ATAN":
                name = "ATAN2"
            self._expect("(")
            args = [self._expr()]
            self._skip()
            while self.text.startswith(",", self.pos):
                self.pos += 1
                args.append(self._expr())
                self._skip()
            self._expect(")")
        n_args, fn = FUNCTIONS.get(name, (1, None))
        if fn is None:
            raise self._error(f"unknown function {name}", start, name)
        if len(args) != n_args:
            raise self._error(f"{name} takes {n_args} argument(s), got {len(args)}", start, name)
        try:
            return float(fn(*args))
        except (ValueError, ZeroDivisionError, OverflowError) as exc:
            raise self._error(f"cannot evaluate {name}: {exc}", start, name) from None

    def _expect(self, ch: str) -> None:
        self._skip()
        if not self.text.startswith(ch, self.pos):
            raise self._error(f"'{ch}' expected", self.pos)
        self.pos += len(ch)


def evaluate(
    text: str, pos: int, iso: bool, lookup: Callable[[str, int], float]
) -> tuple[float, int]:
    """Evaluate the expression in ``text`` starting at ``pos``.

    Returns ``(value, end_pos)``; stops at the first character that cannot
    continue the expression (a space before the next word, a comma, ...).
    """
    ev = Evaluator(text, pos, iso, lookup)
    value = ev.parse()
    if isinstance(value, float) and not math.isfinite(value):
        raise ExprError("expression is not a finite number", pos, text[pos : ev.pos])
    return value, ev.pos
