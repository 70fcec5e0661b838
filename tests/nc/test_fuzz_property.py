"""Property: any text either reads into blocks or raises the project's error, never anything else."""

from __future__ import annotations

from hypothesis import given, strategies as st

from controller.errors import CncError
from controller.nc import Motion, read_program
from tests.conftest import corpus_files

NC_ALPHABET = "GXYZIJKFRNMPQLSTDHOABCEUVW0123456789.-+ =[]()#<>;:*/\"_%$,\t\nAC" + "bsplinecsd"
WORDS = ["G0", "G1", "G2", "G3", "G4", "G17", "G18", "G19", "G90", "G91", "G64", "G642", "BSPLINE",
         "CSPLINE", "ASPLINE", "SD=2", "PW=0.5", "PL=1", "CR=5", "I=AC(1)", "X=IC(2)", "F100", "X1",
         "Y-2", "Z.5", "I1", "J-1", "K0", "R2", "R1=3", "X=R1", "M30", "M0", "GOTOB L1", "L1:", "IF R1>2",
         "ENDIF", "WHILE R1<3", "ENDWHILE", "#1=2", "X#1", "X[#1*2]", "G5.2 P1 L3", "G5.3", "G6.2 P3 K0",
         "TRANS X1", "DEF REAL A=1", "CYCLE832(0.01,1)", "(comment)", "; c", "G5 I1 J1 P1 Q1", "G5.1 I1 J1",
         "O100", "N10", "G92 X0", "G81", "M98 P1", "G4 F1", "G4 P1"]


def _read(text: str, dialect):
    try:
        prog = read_program("fuzz.nc", text=text, dialect=dialect)
    except CncError as exc:
        assert exc.render()  # renders without failing
        return
    for b in prog.blocks:
        assert len(b.end_mm) == 3 and all(v == v for v in b.end_mm)  # no NaN
        if b.motion not in (Motion.RAPID, Motion.DWELL, Motion.STOP, Motion.EVENT):
            assert b.feed_mm_s > 0


@given(st.text(alphabet=NC_ALPHABET, max_size=200), st.sampled_from([None, "sinumerik", "fanuc", "linuxcnc"]))
def test_random_text(text, dialect):
    _read(text, dialect)


@given(st.lists(st.lists(st.sampled_from(WORDS), min_size=1, max_size=5).map(" ".join), max_size=25),
       st.sampled_from(["sinumerik", "fanuc", "linuxcnc"]))
def test_random_word_programs(lines, dialect):
    _read("\n".join(lines), dialect)


def _corpus_lines() -> list[str]:
    lines: list[str] = []
    for path in corpus_files():
        with open(path, "rb") as fh:
            lines.extend(fh.read().decode("latin-1").splitlines()[:60])
    return lines or ["G1 X1 Y2 F100"]


CORPUS_LINES = _corpus_lines()


@st.composite
def mutated(draw):
    line = draw(st.sampled_from(CORPUS_LINES))
    for _ in range(draw(st.integers(0, 3))):
        if not line:
            break
        i = draw(st.integers(0, len(line) - 1))
        op = draw(st.sampled_from(["delete", "insert", "replace"]))
        ch = draw(st.sampled_from(NC_ALPHABET))
        line = line[:i] + (ch if op != "delete" else "") + line[i + (op != "insert"):]
    return line


@given(st.lists(mutated(), min_size=1, max_size=10), st.sampled_from([None, "sinumerik", "fanuc", "linuxcnc"]))
def test_mutated_corpus_lines(lines, dialect):
    _read("\n".join(lines), dialect)
