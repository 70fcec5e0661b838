"""G and M code tables per dialect: which codes vcnc models, which are no-ops, which it refuses.

G codes are keyed by ``round(10 * value)`` so ``G5.1`` (51) and ``G05.1`` (51)
are the same and ``G642`` is 6420.  Each entry is ``(group, meaning)``; two
codes of one group in one block are an error.  Groups:

``motion``   G0 G1 G2 G3 (and spline/NURBS modes)
``plane``    G17 G18 G19          ``distance``  G90 G91
``units``    G20 G21 / G70 G71 G700 G710
``path``     G60 G61 G64 G641 G642 G645 ... (modal path control)
``stop``     G9 (non-modal exact stop)   ``dwell``  G4
``feedmode`` G93 G94 G95          ``arcmode``  G90.1 G91.1 (LinuxCNC)
``frame``    G53 G153 G92 G28 G30 ...   ``workoffset``  G54..G59 (Sinumerik G54..G57, G500)
``data``     G10 (L2: set a work offset)
``retract``  G98 G99 (canned-cycle return level; the cycles G73 G74 G81..G89 are ``motion`` codes)
``noop``     accepted, documented no-ops (with a warning where they change the real machine's path)
``refused``  recognised but not simulated: an error naming the word
"""

from __future__ import annotations

from enum import Enum


class Dialect(Enum):
    SINUMERIK = "sinumerik"
    FANUC = "fanuc"  # ISO 6983 / Fanuc / Haas / Hurco ISO mode
    LINUXCNC = "linuxcnc"

    @property
    def iso(self) -> bool:
        return self is not Dialect.SINUMERIK


def g(value: float) -> int:
    """Key of a G code: ``g(5.1) == 51``, ``g(642) == 6420``."""
    return round(value * 10)


_COMMON: dict[int, tuple[str, str]] = {
    g(0): ("motion", "G0"), g(1): ("motion", "G1"), g(2): ("motion", "G2"), g(3): ("motion", "G3"),
    g(4): ("dwell", "G4"), g(9): ("stop", "G9"),
    g(17): ("plane", "XY"), g(18): ("plane", "ZX"), g(19): ("plane", "YZ"),
    g(90): ("distance", "ABS"), g(91): ("distance", "INC"),
    g(94): ("feedmode", "PER_MIN"), g(95): ("feedmode", "PER_REV"), g(93): ("feedmode", "INVERSE"),
    g(40): ("noop", "cutter radius compensation off"),
    g(41): ("warn", "cutter radius compensation left is not applied: the path is the programmed contour"),
    g(42): ("warn", "cutter radius compensation right is not applied: the path is the programmed contour"),
    g(53): ("frame", "MACHINE"),
    g(54): ("workoffset", "G54"), g(55): ("workoffset", "G55"), g(56): ("workoffset", "G56"),
    g(57): ("workoffset", "G57"),
    g(64): ("path", "G64"),
}

_SINUMERIK: dict[int, tuple[str, str]] = {
    g(60): ("path", "G60"), g(641): ("path", "G641"), g(642): ("path", "G642"),
    g(643): ("path", "G642"), g(644): ("path", "G642"), g(645): ("path", "G645"),
    g(70): ("units", "INCH_GEOMETRY"), g(71): ("units", "MM"),
    g(700): ("units", "INCH"), g(710): ("units", "MM"),
    g(153): ("frame", "MACHINE"), g(500): ("workoffset", "G500"),
    g(290): ("noop", "Siemens mode"), g(291): ("refused", "ISO dialect mode G291 (read the program as ISO: --dialect fanuc)"),
    g(25): ("warn", "working-area limit G25 is not simulated"),
    g(26): ("warn", "working-area limit G26 is not simulated"),
    g(450): ("noop", "transition circle at outer corners (with G41/G42 only)"),
    g(451): ("noop", "intersection at outer corners (with G41/G42 only)"),
    g(601): ("noop", "exact stop fine"), g(602): ("noop", "exact stop coarse"),
    g(603): ("noop", "exact stop at interpolation end"),
    g(110): ("refused", "polar coordinates G110"), g(111): ("refused", "polar coordinates G111"),
    g(112): ("refused", "polar coordinates G112"), g(33): ("refused", "thread cutting G33"),
    g(331): ("refused", "rigid tapping G331"), g(332): ("refused", "rigid tapping G332"),
}

_ISO: dict[int, tuple[str, str]] = {
    g(20): ("units", "INCH"), g(21): ("units", "MM"),
    g(28): ("frame", "REFERENCE"), g(30): ("frame", "REFERENCE2"),
    g(43): ("warn", "tool length compensation is not applied: positions are tool-tip program coordinates"),
    g(44): ("warn", "tool length compensation is not applied: positions are tool-tip program coordinates"),
    g(49): ("noop", "tool length compensation off"),
    g(58): ("workoffset", "G58"), g(59): ("workoffset", "G59"),
    g(10): ("data", "G10"),
    g(92): ("frame", "SET_POSITION"), g(92.1): ("frame", "CANCEL_POSITION"),
    g(92.2): ("frame", "CANCEL_POSITION"),
    g(98): ("retract", "INITIAL"), g(99): ("retract", "R"),
    g(15): ("noop", "polar coordinates off"), g(16): ("refused", "polar coordinates G16"),
    g(68): ("refused", "coordinate rotation G68"), g(69): ("noop", "coordinate rotation off"),
    g(51): ("refused", "scaling G51"), g(50): ("noop", "scaling off"),
    g(33): ("refused", "thread cutting G33"), g(31): ("refused", "skip function G31"),
    g(76): ("refused", "threading/boring cycle G76"),
    g(6.2): ("motion", "NURBS_FANUC"),
    g(73): ("motion", "G73"), g(81): ("motion", "G81"), g(82): ("motion", "G82"),
    g(83): ("motion", "G83"), g(85): ("motion", "G85"), g(86): ("motion", "G86"),
    g(89): ("motion", "G89"), g(80): ("cycle_cancel", "G80"),  # Fanuc group 09: may share a block with G0
    g(74): ("motion", "G74"), g(84): ("motion", "G84"),  # rigid tapping, left- and right-hand
    g(87): ("refused", "back boring cycle G87"), g(88): ("refused", "boring cycle G88 (manual retract)"),
}

_FANUC: dict[int, tuple[str, str]] = {
    g(61): ("path", "G60"),  # Fanuc G61: exact stop check mode
    g(62): ("path", "G64"),  # automatic corner override: planned as G64
    g(63): ("path", "G64"),  # tapping mode
    g(5.1): ("lookahead", "AICC"),  # AI contour control (Q1 on / Q0 off)
    g(8): ("lookahead", "PREVIEW"),  # G08 P1 / P0 look-ahead
    g(5): ("refused", "high-speed cycle machining G05 (binary data)"),
    g(65): ("refused", "macro call G65"), g(66): ("refused", "modal macro call G66"),
}

_LINUXCNC: dict[int, tuple[str, str]] = {
    g(61): ("path", "G64_EXACT_PATH"), g(61.1): ("path", "G60"),
    g(5): ("motion", "G5"), g(5.1): ("motion", "G5.1"),
    g(5.2): ("motion", "NURBS_LCNC"), g(5.3): ("nurbs_end", "G5.3"),
    g(90.1): ("arcmode", "ABS"), g(91.1): ("arcmode", "INC"),
    g(59.1): ("warn", "work offset G59.1 is not applied"), g(59.2): ("warn", "work offset G59.2 is not applied"),
    g(59.3): ("warn", "work offset G59.3 is not applied"),
    g(43.1): ("warn", "dynamic tool length offset is not applied"),
    g(40.1): ("noop", ""), g(7): ("refused", "lathe diameter mode G7"), g(8): ("noop", "lathe radius mode"),
    g(38.2): ("refused", "probing G38.2"), g(38.3): ("refused", "probing G38.3"),
    g(38.4): ("refused", "probing G38.4"), g(38.5): ("refused", "probing G38.5"),
    g(28.1): ("noop", "store reference position"),
    g(30.1): ("noop", "store reference position"),
    g(96): ("noop", "constant surface speed"), g(97): ("noop", "constant spindle speed"),
}

G_TABLES: dict[Dialect, dict[int, tuple[str, str]]] = {
    Dialect.SINUMERIK: {**_COMMON, **_SINUMERIK},
    Dialect.FANUC: {**_COMMON, **_ISO, **_FANUC},
    Dialect.LINUXCNC: {**_COMMON, **_ISO, **_LINUXCNC},
}

# M codes: code -> (kind, description).  kind: "stop", "end", "call", "return",
# "spindle" (M3/M4: the line's modal spindle speed, see resolve), "event" (an EVENT block after
# the line's motion: its time is the machine model's [cycle] table); anything else is accepted
# with an "ignored" warning.
M_CODES: dict[int, tuple[str, str]] = {
    0: ("stop", "programmed stop"),
    1: ("event", "optional stop (the machine's optional-stop switch)"),
    2: ("end", "program end"),
    30: ("end", "program end"),
    17: ("end", "subprogram end"),
    3: ("spindle", "spindle on clockwise"),
    4: ("spindle", "spindle on counter-clockwise"),
    5: ("event", "spindle stop"),
    6: ("event", "tool change"),
    7: ("event", "coolant (mist)"),
    8: ("event", "coolant on"),
    9: ("event", "coolant off"),
    98: ("call", "subprogram call"),
    99: ("return", "subprogram return"),
}

# Sinumerik keywords: name -> (kind, description)
#   kind "modal": modelled by the interpreter;  "noop": accepted, silently;
#   "warn": accepted with a warning;  "refused": an error.
SINUMERIK_KEYWORDS: dict[str, tuple[str, str]] = {
    **{k: ("modal", "") for k in (
        "BSPLINE CSPLINE ASPLINE BAUTO BNAT BTAN EAUTO ENAT ETAN SOFT BRISK DRIVE FFWON FFWOF "
        "COMPON COMPCURV COMPCAD COMPOF TRANS ATRANS SUPA RET"
    ).split()},
    "STOPRE": ("noop", "preprocessing stop"),
    "FNORM": ("noop", "normal feed (the default)"),
    "FLIN": ("noop", "linear feed profile"),
    "CFC": ("noop", "constant feed on the contour"),
    "CFTCP": ("noop", "constant feed at the tool centre point"),
    "TRAFOOF": ("noop", "transformation off (3-axis model)"),
    "DIAMOF": ("noop", "diameter programming off"),
    "SOFTA": ("noop", "axis jerk limit (per axis) on"),
    "BRISKA": ("noop", "axis acceleration step on"),
    "CPRECON": ("warn", "contour precision CPRECON is not simulated"),
    "CPRECOF": ("noop", "contour precision off"),
    "UPATH": ("noop", "spline parameter follows the path"),
    "SPATH": ("noop", "spline parameter is the arc length"),
    "TOFFON": ("warn", "tool offset TOFFON is not applied"),
    "TOFFOF": ("noop", ""),
    "ORIWKS": ("noop", "orientation in workpiece coordinates (3-axis model)"),
    "ORIMKS": ("noop", "orientation in machine coordinates (3-axis model)"),
    "TRAORI": ("refused", "5-axis transformation TRAORI"),
    "ROT": ("refused", "frame rotation ROT"), "AROT": ("refused", "frame rotation AROT"),
    "SCALE": ("refused", "frame scaling SCALE"), "ASCALE": ("refused", "frame scaling ASCALE"),
    "MIRROR": ("refused", "frame mirroring MIRROR"), "AMIRROR": ("refused", "frame mirroring AMIRROR"),
    "CIP": ("refused", "circle through an intermediate point CIP"),
    "CT": ("refused", "tangential circle CT"),
    "POLY": ("refused", "polynomial interpolation POLY"),
    "MCALL": ("warn", "modal subprogram call MCALL is not simulated"),
}
