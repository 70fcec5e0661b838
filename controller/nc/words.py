"""NC line scanner: one upper-cased line -> a list of :class:`Word`.

The scanner knows the *syntax* of the three dialects (where a word starts and
ends, comments, strings, expressions); the interpreter gives the words their
meaning.  Expressions are evaluated while scanning, through a ``lookup``
callback, so the interpreter never re-parses text.

Word kinds
----------
``ADDR``     letter + value: ``X10``, ``G64``, ``G05.1``, ``X=AC(5)``, ``F#4``, ``X[#1*2]``
``NAMED``    ``NAME=value`` with a multi-letter name or a variable: ``CR=20``, ``R1=5``,
             ``_X_HOME=0``, ``#1=[#1+1]`` (``value`` may be None for a string)
``KEYWORD``  a bare identifier: ``BSPLINE``, ``SOFT``, ``TRAFOOF``, ``MATERIAL_UPDATE``
``CALL``     ``NAME(args)``: ``CYCLE832(0.01,1)``, ``MSG("x")``; ``args`` is the raw text
``LABEL``    ``NAME:`` at the start of a block (Sinumerik jump label)
``FLOW``     the rest of the line is a control statement (``IF``, ``GOTOF``, ``CASE``,
             ``DEF``, ``WHILE``...): ``text`` holds it and ``column`` where it starts
``PROGRAM``  an ISO program number ``O1234`` / ``:1234``, or a LinuxCNC o-word

:func:`split_args` splits the argument text of a ``CALL`` (or a ``DEF`` list) at
its top-level commas.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from controller.nc.expr import MAX_NUMBER, ExprError, evaluate, number_value

ADDR, NAMED, KEYWORD, CALL, LABEL, FLOW, PROGRAM = range(7)

ASCII_UPPER = str.maketrans("abcdefghijklmnopqrstuvwxyz", "ABCDEFGHIJKLMNOPQRSTUVWXYZ")

_SPACE = re.compile(r"[ \t]*")
_IDENT = re.compile(r"[A-Z_$][A-Z0-9_$]*")
_LETTERS = re.compile(r"[A-Z]+")
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)")
_STRING = re.compile(r'"[^"]*"')
_FLOW_SIEMENS = frozenset(
    "IF ELSE ENDIF GOTO GOTOF GOTOB GOTOC CASE DEF WHILE ENDWHILE FOR ENDFOR REPEAT UNTIL "
    "LOOP ENDLOOP PROC EXTERN".split()
)
_FLOW_ISO = re.compile(r"(IF|GOTO|WHILE|END\d*|DO\d*|THEN|ELSE)\b")


class Word:
    """One scanned word.  ``column`` is 0-based; ``text`` is the source text."""

    __slots__ = ("kind", "key", "value", "column", "text", "mode", "args")

    def __init__(self, kind: int, key: str, value: float | None, column: int, text: str,
                 mode: str = "", args: str = ""):
        self.kind = kind
        self.key = key
        self.value = value
        self.column = column
        self.text = text
        self.mode = mode  # "AC" / "IC" for Sinumerik X=AC(..)
        self.args = args

    def __repr__(self) -> str:  # for debugging and test failure messages
        return f"Word({self.kind}, {self.key!r}, {self.value!r}, col={self.column})"


class ScanError(Exception):
    """Syntax error at ``column`` (0-based) on the offending ``word``."""

    def __init__(self, message: str, column: int, word: str):
        super().__init__(message)
        self.message = message
        self.column = column
        self.word = word


Lookup = Callable[[str, int], float]


def checked_number(text: str, column: int) -> float:
    """The value of a number word's text at ``column`` (0-based), within the NC value range
    (:data:`controller.nc.expr.MAX_NUMBER`), else :class:`ScanError` at that column."""
    try:
        return number_value(text, column)
    except ExprError as exc:
        raise ScanError(exc.message, exc.column, exc.word) from None


def _word_at(text: str, pos: int) -> str:
    m = re.compile(r"[^ \t;]+").match(text, pos)
    return m.group(0) if m else text[pos : pos + 1]


def _match_paren(text: str, pos: int, open_ch: str, close_ch: str) -> int:
    """Index just after the bracket closing the one at ``pos`` (strings skipped)."""
    depth = 0
    i = pos
    n = len(text)
    while i < n:
        ch = text[i]
        if ch == '"':
            end = text.find('"', i + 1)
            if end < 0:
                raise ScanError("unterminated string", i, text[i:])
            i = end + 1
            continue
        if ch == open_ch:
            depth += 1
        elif ch == close_ch:
            depth -= 1
            if depth == 0:
                return i + 1
        i += 1
    raise ScanError(f"'{open_ch}' is never closed", pos, _word_at(text, pos))


def _value(text: str, pos: int, iso: bool, lookup: Lookup) -> tuple[float, int]:
    try:
        return evaluate(text, pos, iso, lookup)
    except ExprError as exc:
        raise ScanError(exc.message, exc.column, exc.word or _word_at(text, exc.column)) from None


def scan_line(text: str, iso: bool, lookup: Lookup) -> list[Word]:
    """Split one upper-cased NC line into words.

    Parameters
    ----------
    text : str
        The line, upper-cased outside strings by the caller (ASCII only, so
        columns match the original line).
    iso : bool
        ISO syntax (LinuxCNC/Fanuc: ``( )`` comments, ``[ ]`` and ``#``) instead
        of Sinumerik's.
    lookup : callable
        ``lookup(name, column) -> float`` for variables in expressions.
    """
    words: list[Word] = []
    pos = 0
    n = len(text)
    while True:
        pos = _SPACE.match(text, pos).end()
        if pos >= n:
            return words
        ch = text[pos]
        if ch == ";":
            return words
        if ch == "(":  # a comment (in Sinumerik too at the start of a word: CAM posts write them)
            end = text.find(")", pos)
            if end < 0:
                raise ScanError("comment '(' is never closed", pos, text[pos:])
            pos = end + 1
            continue
        if ch == "%" and not words:
            return words  # program start/end marker or Sinumerik %_N_..._MPF header
        if iso:
            pos = _scan_iso(text, pos, lookup, words)
        else:
            pos = _scan_siemens(text, pos, lookup, words)
            if pos < 0:
                return words


def _scan_iso(text: str, pos: int, lookup: Lookup, words: list[Word]) -> int:
    ch = text[pos]
    start = pos
    if ch == "#":  # parameter assignment  #1 = expr, #<name> = expr
        try:
            ev_end = _param_name_end(text, pos)
        except ScanError:
            raise
        name_text = text[pos:ev_end]
        key = _param_key(name_text, pos, lookup)
        p = _SPACE.match(text, ev_end).end()
        if not text.startswith("=", p):
            raise ScanError(f"'=' expected after parameter {name_text.strip()}", pos, name_text)
        value, end = _value(text, p + 1, True, lookup)
        words.append(Word(NAMED, key, value, start, text[start:end]))
        return end
    if ch == ":" and not words:  # Fanuc program number ':0097'
        m = re.compile(r":\s*\d+").match(text, pos)
        if m:
            words.append(Word(PROGRAM, "O", checked_number(m.group(0)[1:].strip(), pos + 1), start, m.group(0)))
            return m.end()
    if "A" <= ch <= "Z":
        m = _FLOW_ISO.match(text, pos)
        if m and not _is_iso_value_start(text, pos + 1):
            words.append(Word(FLOW, m.group(1), None, start, text[pos:]))
            return len(text)
        p = _SPACE.match(text, pos + 1).end()
        if p < len(text) and _is_iso_value_start(text, p):
            if ch == "O" and not words:
                return _scan_o_word(text, pos, p, lookup, words)
            value, end = _value(text, p, True, lookup)
            words.append(Word(ADDR, ch, value, start, text[start:end]))
            return end
        m = _LETTERS.match(text, pos)
        raise ScanError(f"unknown word '{m.group(0)}'", pos, _word_at(text, pos))
    raise ScanError(f"unexpected character '{ch}'", pos, _word_at(text, pos))


def _is_iso_value_start(text: str, p: int) -> bool:
    if p >= len(text):
        return False
    c = text[p]
    if c in "0123456789.-+[#":
        return True
    # a function value such as X SIN[30]
    m = _LETTERS.match(text, p)
    return bool(m) and text.startswith("[", m.end())


def _scan_o_word(text: str, pos: int, p: int, lookup: Lookup, words: list[Word]) -> int:
    """``O1000`` program number, or a LinuxCNC o-word (``o100 sub``)."""
    m = re.compile(r"\d+|<[^>]*>").match(text, p)
    if not m:
        raise ScanError("program number expected after O", pos, _word_at(text, pos))
    rest = text[m.end() :].strip()
    keyword = _LETTERS.match(rest)
    words.append(
        Word(PROGRAM, "O", checked_number(m.group(0), p) if m.group(0).isdigit() else None, pos,
             text[pos : m.end()], args=keyword.group(0) if keyword else "")
    )
    if keyword:
        return len(text)  # o-word control statement: the interpreter refuses or runs it
    return m.end()


def _param_name_end(text: str, pos: int) -> int:
    p = pos + 1
    if text.startswith("<", p):
        end = text.find(">", p)
        if end < 0:
            raise ScanError("unterminated '#<name>'", pos, _word_at(text, pos))
        return end + 1
    if text.startswith("[", p):
        return _match_paren(text, p, "[", "]")
    m = re.compile(r"\d+").match(text, p)
    if not m:
        raise ScanError("parameter number expected after '#'", pos, _word_at(text, pos))
    return m.end()


def _param_key(name_text: str, pos: int, lookup: Lookup) -> str:
    inner = name_text[1:]
    if inner.startswith("<"):
        return "#<" + inner[1:-1].replace(" ", "") + ">"
    if inner.startswith("["):
        value, _ = _value(inner, 0, True, lookup)
        if not abs(value) < MAX_NUMBER:
            raise ScanError(f"parameter number {value:g} is out of range", pos, name_text)
        return f"#{int(value)}"
    return f"#{int(checked_number(inner, pos + 1))}"


def _scan_siemens(text: str, pos: int, lookup: Lookup, words: list[Word]) -> int:
    ch = text[pos]
    start = pos
    m = _IDENT.match(text, pos)
    if not m:
        raise ScanError(f"unexpected character '{ch}'", pos, _word_at(text, pos))
    name = m.group(0)
    after = _SPACE.match(text, m.end()).end()
    nxt = text[after : after + 1]
    if name in _FLOW_SIEMENS:
        words.append(Word(FLOW, name, None, start, text[start:]))
        return -1
    if nxt == "=" and not text.startswith("==", after):
        return _scan_named(text, start, name, after + 1, lookup, words)
    if nxt == "[" and name == "R":  # R[expr] = value
        close = _match_paren(text, after, "[", "]")
        index, _ = _value(text[: close - 1], after + 1, False, lookup)
        p = _SPACE.match(text, close).end()
        if not text.startswith("=", p):
            raise ScanError("'=' expected after R[...]", start, text[start:close])
        return _scan_named(text, start, f"R{int(index)}", p + 1, lookup, words)
    if nxt == "(" and after == m.end():
        end = _match_paren(text, after, "(", ")")
        words.append(Word(CALL, name, None, start, text[start:end], args=text[after + 1 : end - 1]))
        return end
    if nxt == ":" and all(w.key == "N" for w in words):
        words.append(Word(LABEL, name, None, start, text[start : after + 1]))
        return after + 1
    # letter address with a number: X10, G1, N10G1X10 (split at the number)
    if len(text) > pos + 1 and text[pos + 1] in "0123456789.-+" and "A" <= ch <= "Z":
        num = _NUMBER.match(text, pos + 1)
        if not num:
            raise ScanError(f"bad number after {ch}", pos, _word_at(text, pos))
        end = num.end()
        words.append(Word(ADDR, ch, checked_number(num.group(0), pos), start, text[start:end]))
        return end
    words.append(Word(KEYWORD, name, None, start, name))
    return m.end()


def _scan_named(text: str, start: int, name: str, p: int, lookup: Lookup, words: list[Word]) -> int:
    """``NAME=value``: a number, expression, ``AC(..)``/``IC(..)`` or a string."""
    p = _SPACE.match(text, p).end()
    s = _STRING.match(text, p)
    if s:
        words.append(Word(NAMED, name, None, start, text[start : s.end()], args=s.group(0)[1:-1]))
        return s.end()
    mode = ""
    for fn in ("AC", "IC"):
        if text.startswith(fn, p) and text[p + 2 : p + 3] == "(" :
            mode = fn
            close = _match_paren(text, p + 2, "(", ")")
            value, end = _value(text[: close - 1], p + 3, False, lookup)
            if end != close - 1:
                raise ScanError(f"bad expression in {fn}()", end, _word_at(text, end))
            words.append(Word(NAMED, name, value, start, text[start:close], mode=mode))
            return close
    value, end = _value(text, p, False, lookup)
    words.append(Word(NAMED, name, value, start, text[start:end]))
    return end


def split_args(text: str) -> list[str]:
    """Split ``text`` at the commas outside brackets and strings: ``"1,(2,3),\"a,b\""`` -> 3 pieces.

    The pieces keep their spaces; an empty text is one empty piece.
    """
    out, depth, cur, in_str = [], 0, [], False
    for ch in text:
        if ch == '"':
            in_str = not in_str
        elif not in_str and ch in "([":
            depth += 1
        elif not in_str and ch in ")]":
            depth -= 1
        if ch == "," and depth == 0 and not in_str:
            out.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    out.append("".join(cur))
    return out
