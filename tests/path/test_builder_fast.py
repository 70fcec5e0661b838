"""The columnar path builder gives the per-block reference's Path, and its errors.

``tests/path/builder_reference.py`` builds the Path with one Python step per block;
``build_path`` reads the blocks as columns.  Every array, number, event and element of the two
Paths must agree (numbers within 1e-12 relative: ``builder_reference.differences``), and a bad
program must raise the same error with the same message and location.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controller.errors import SourceLocation
from controller.nc import read_program
from controller.nc.blocks import ArcData, Block, Modal, Motion, PathMode, Plane, SplineData, SplineKind
from controller.path import PathSettings, build_path
from controller.path.settings import ZERO_LENGTH_MM
from machine_models import load_machine
from tests.conftest import corpus_params
from tests.path.builder_reference import build_path_reference, differences


def _outcome(build, blocks, settings):
    try:
        return build(blocks, settings)
    except Exception as exc:  # the same error, message and location
        return (type(exc).__name__, str(exc), getattr(exc, "loc", None), getattr(exc, "word", None))


def assert_same_as_reference(blocks, settings=None):
    expected = _outcome(build_path_reference, blocks, settings)
    got = _outcome(build_path, blocks, settings)
    assert differences(expected, got) == []
    return got


# --- random programs ---------------------------------------------------------------------

_TINY = [0.0, 1e-12, 5e-10, math.nextafter(ZERO_LENGTH_MM, 0.0), ZERO_LENGTH_MM,
         math.nextafter(ZERO_LENGTH_MM, 1.0), 2e-9, 1e-6]
_MODES = [PathMode.CONTINUOUS, PathMode.ROUND_TOLERANCE, PathMode.ROUND_DISTANCE, PathMode.ROUND_TANGENT,
          PathMode.EXACT_STOP]
_STEPS = ["line"] * 6 + ["rapid", "zero", "tiny", "arc", "arc", "radius_arc", "bad_arc", "dwell", "stop",
                         "spline", "bad_spline", "modal", "modal"]


class _Program:
    """Blocks as the reader makes them, with a few liberties: numpy coordinates, start tuples
    that are copies of the previous end rather than the same object."""

    def __init__(self, numpy_coordinates: bool):
        self.numpy = numpy_coordinates
        self.pos = (0.0, 0.0, 0.0)
        self.modal = Modal()
        self.blocks: list[Block] = []

    def add(self, draw, motion, end, **kw):
        end = tuple((np.float64(v) if self.numpy else float(v)) for v in end)
        start = self.pos if draw(st.integers(0, 4)) else tuple(list(self.pos))  # sometimes a copy
        line = len(self.blocks) + 1
        kw.setdefault("exact_stop", draw(st.integers(0, 9)) == 0)
        self.blocks.append(Block(SourceLocation("<random>", line, 1, f"N{line}"), motion, start, end,
                                 draw(st.sampled_from([10.0, 25.0])), self.modal, **kw))
        self.pos = end


def _unit(draw):
    v = np.array(draw(st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3)))
    return v / np.linalg.norm(v) if np.linalg.norm(v) > 1e-3 else np.array([1.0, 0.0, 0.0])


def _arc(draw, prog: _Program, bad: bool, radius_form: bool) -> None:
    a, b, n = prog.modal.plane.axes
    p = np.array(prog.pos, float)
    r = draw(st.floats(0.5, 20.0))
    phi = draw(st.floats(-math.pi, math.pi))
    centre = p.copy()
    centre[a], centre[b] = p[a] - r * math.cos(phi), p[b] - r * math.sin(phi)
    sweep = draw(st.floats(-2 * math.pi, 2 * math.pi))
    r_end = r + (draw(st.sampled_from([0.05, -0.2])) if bad else draw(st.sampled_from([0.0, 0.0, 1e-3])))
    end = centre.copy()
    end[a], end[b] = centre[a] + r_end * math.cos(phi + sweep), centre[b] + r_end * math.sin(phi + sweep)
    end[n] = p[n] + draw(st.sampled_from([0.0, 0.0, 0.7, -2.0]))
    motion = draw(st.sampled_from([Motion.ARC_CW, Motion.ARC_CCW]))
    if radius_form:
        data = ArcData(None, draw(st.sampled_from([1.0, -1.0])) * (0.2 * r if bad else r))
    else:
        data = ArcData(tuple(float(v) for v in centre), None, draw(st.sampled_from([0, 0, 0, 1])))
    prog.add(draw, motion, end, arc=data)


@st.composite
def programs(draw):
    prog = _Program(draw(st.integers(0, 3)) == 0)
    for step in draw(st.lists(st.sampled_from(_STEPS), min_size=1, max_size=40)):
        p = np.array(prog.pos, float)
        if step in ("line", "rapid"):
            prog.add(draw, Motion.RAPID if step == "rapid" else Motion.LINEAR,
                     p + draw(st.floats(0.01, 30.0)) * _unit(draw))
        elif step in ("zero", "tiny"):
            d = 0.0 if step == "zero" else draw(st.sampled_from(_TINY))
            prog.add(draw, draw(st.sampled_from([Motion.LINEAR, Motion.RAPID])), p + d * _unit(draw))
        elif step in ("arc", "radius_arc", "bad_arc"):
            if draw(st.integers(0, 3)) == 0:
                prog.modal = replace(prog.modal, plane=draw(st.sampled_from(list(Plane))))
            _arc(draw, prog, bad=step == "bad_arc" and draw(st.integers(0, 2)) == 0,
                 radius_form=step == "radius_arc")
        elif step == "dwell":
            prog.add(draw, Motion.DWELL, p, dwell_s=draw(st.sampled_from([0.0, 0.5])))
        elif step == "stop":
            prog.add(draw, Motion.STOP, p, stop_code=draw(st.sampled_from(["M0", "M1", "M2", "m30"])))
        elif step == "spline":
            kind = draw(st.sampled_from([SplineKind.BSPLINE, SplineKind.CSPLINE, SplineKind.ASPLINE]))
            for k in range(draw(st.integers(1, 6))):
                p = p + draw(st.floats(0.5, 5.0)) * _unit(draw)
                prog.add(draw, Motion.SPLINE, p, spline=SplineData(kind, starts_curve=k == 0))
        elif step == "bad_spline" and draw(st.integers(0, 3)) == 0:
            prog.add(draw, Motion.SPLINE, p + _unit(draw), spline=None)
        elif step == "modal":
            mode = draw(st.sampled_from(_MODES))
            prog.modal = replace(prog.modal, path_mode=mode,
                                 contour_tolerance_mm=draw(st.sampled_from([None, None, 0.0, 0.05, 1.0])),
                                 rounding_distance_mm=draw(st.sampled_from([None, 0.0, 0.3, 2.0])))
    settings = PathSettings(rounding=draw(st.booleans()), rounding_tolerance_mm=draw(st.sampled_from([0.01, 0.3])),
                            cspline_window=draw(st.sampled_from([0, 4, 8])))
    return prog.blocks, settings


@given(programs())
def test_random_programs_match_the_reference(program):
    blocks, settings = program
    assert_same_as_reference(blocks, settings)


@st.composite
def polylines(draw):
    """Long G1 polylines (G642 or G64, a few zero-length blocks): many blends, long running sums."""
    n = draw(st.integers(2, 400))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    steps = rng.normal(size=(n, 3)) * rng.choice([1e-10, 0.05, 1.0, 50.0], size=(n, 1))
    pts = np.cumsum(steps, axis=0) + draw(st.sampled_from([0.0, 1e4]))
    mode = draw(st.sampled_from([PathMode.ROUND_TOLERANCE, PathMode.CONTINUOUS]))
    modal = Modal(path_mode=mode)
    blocks, pos = [], tuple(float(v) for v in pts[0])
    for k, q in enumerate(pts[1:], 2):
        end = tuple(float(v) for v in q)
        blocks.append(Block(SourceLocation("<poly>", k), Motion.LINEAR, pos, end, 20.0, modal))
        pos = end
    return blocks


@given(polylines())
def test_polylines_match_the_reference(blocks):
    assert_same_as_reference(blocks, PathSettings(rounding_tolerance_mm=0.02))


# --- particular programs -----------------------------------------------------------------


def _block(motion, start, end, line=1, **kw):
    return Block(SourceLocation("<t>", line), motion, start, end, 10.0, Modal(), **kw)


@pytest.mark.parametrize("blocks", [
    [],
    [_block(Motion.DWELL, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), dwell_s=1.0)],
    [_block(Motion.LINEAR, (1.0, 2.0, 3.0), (1.0, 2.0, 3.0)), _block(Motion.STOP, (1.0, 2.0, 3.0), (1.0, 2.0, 3.0),
                                                                     line=2, stop_code="M30")],
    [_block(Motion.LINEAR, (0.0, 0.0, 0.0), (1e-9, 0.0, 0.0)),
     _block(Motion.LINEAR, (1e-9, 0.0, 0.0), (1e-9, 0.0, 0.0), line=2, exact_stop=True)],
], ids=["empty", "dwell only", "zero length and M30", "threshold"])
def test_programs_without_elements(blocks):
    path = assert_same_as_reference(blocks)
    assert path.geometry.n_elements == 0


def test_numpy_coordinates_give_float_s_values():
    """A spiral helix with numpy coordinates has a numpy-float length; the Path's s values
    (events, length) are Python floats all the same."""
    f = np.float64
    start, end = (f(10.0), f(0.0), f(0.0)), (f(0.0), f(10.0005), f(3.0))
    blocks = [_block(Motion.LINEAR, (0.0, 0.0, 0.0), start),
              _block(Motion.DWELL, start, start, line=2, dwell_s=0.5),
              _block(Motion.ARC_CCW, start, end, line=3, arc=ArcData((0.0, 0.0, 0.0), None)),
              _block(Motion.STOP, end, end, line=4, stop_code="M0")]
    path = assert_same_as_reference(blocks)
    assert [type(ev.s_mm) for ev in path.events] == [float, float]
    assert type(path.length_mm) is float
    assert path.events[0].s_mm == 10.0 and path.events[1].s_mm == path.length_mm


def test_errors_are_the_first_bad_block_in_program_order():
    ok_arc = ArcData((0.0, 0.0, 0.0), None)
    bad_arc = ArcData((0.0, 0.0, 0.0), None)  # end radius 12 != start radius 10
    blocks = [_block(Motion.LINEAR, (0.0, 0.0, 0.0), (10.0, 0.0, 0.0)),
              _block(Motion.ARC_CCW, (10.0, 0.0, 0.0), (0.0, 10.0, 0.0), line=2, arc=ok_arc),
              _block(Motion.ARC_CCW, (0.0, 10.0, 0.0), (-12.0, 0.0, 0.0), line=3, arc=bad_arc),
              _block(Motion.SPLINE, (-12.0, 0.0, 0.0), (-12.0, 5.0, 0.0), line=4,
                     spline=SplineData(SplineKind.NURBS, knot=0.0, starts_curve=True))]
    result = assert_same_as_reference(blocks)
    assert result[0] == "NcProgramError" and result[2].line == 3
    no_data = blocks[:3] + [_block(Motion.SPLINE, (-12.0, 0.0, 0.0), (-12.0, 5.0, 0.0), line=4)]
    result = assert_same_as_reference(no_data)  # grouping comes first: the spline block is reported
    assert result[1] == "spline block without spline data" and result[2].line == 4


@pytest.mark.slow
@pytest.mark.parametrize("program", corpus_params(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_corpus_programs_match_the_reference(program):
    try:
        blocks = read_program(program).blocks
    except Exception:
        pytest.skip("the reader rejects this program")
    assert_same_as_reference(blocks, PathSettings.from_machine(load_machine("kx10")))


@given(polylines())
def test_s_is_the_sum_of_the_line_lengths(blocks):
    """Without rounding, each line element starts at the exact sum (math.fsum) of the lengths of
    the lines before it, and the path ends at the sum of all, within 1e-12 relative."""
    path = build_path(blocks, PathSettings(rounding=False))
    moving = [math.dist(b.start_mm, b.end_mm) for b in blocks]
    lengths = [d for d in moving if d > ZERO_LENGTH_MM]
    exact_starts = [math.fsum(lengths[:k]) for k in range(len(lengths))]
    table = path.element_table
    np.testing.assert_allclose(table.length_mm, lengths, rtol=1e-12, atol=0)
    np.testing.assert_allclose(table.s_start_mm, exact_starts, rtol=1e-12, atol=0)
    assert path.length_mm == pytest.approx(math.fsum(lengths), rel=1e-12, abs=0)


@pytest.mark.parametrize("wait", ["feed", "next_move"])
def test_spindle_waits_match_the_reference_in_both_modes(wait):
    """M3/M4/S/M5 between G0, G1 and arcs, zero-length moves and an M3 on a motion block."""
    text = ("G21 G90\nG0 X10 Y0 Z50 S12000 M3\nG0 Z5 M8\nG1 Z0 F600\nG1 X40\nS8000\nG0 X40\nG2 X50 Y10 R10\n"
            "M4\nG1 X60\nG0 Z50\nM5\nM9\nM1\nT2 M6\nG0 X0 S6000 M3\nG0 Z5\nG1 Z0\nS6000\nG1 X5\nM30\n")
    blocks = read_program("t.nc", text=text, dialect="fanuc").blocks
    machine = load_machine("kx10", [f"cycle.spindle_wait={wait}", "cycle.spindle_settle_s=0.75"])
    assert_same_as_reference(blocks, PathSettings.from_machine(machine))
    assert sum(ev.kind == "spindle" for ev in build_path(blocks, PathSettings.from_machine(machine)).events) >= 3
