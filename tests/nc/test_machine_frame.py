"""Work offsets, G10 L2, machine coordinates (G53/SUPA) and reference returns (G28/G30).

The blocks are in machine coordinates: programmed absolute value + the active work offset."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.nc import MachineFrame, Motion
from tests.nc.reading import blocks, errors

FRAME = MachineFrame({"G54": (100.0, 200.0, -50.0), "G55": (10.0, 0.0, 0.0), "G59": (-1.0, -2.0, -3.0)},
                     home_mm=(400.0, 300.0, 250.0), g30_mm=(1.0, 2.0, 3.0))
PROGRAM = "G21 G90 G0 X1 Y2 Z3\nG1 X5 Y-4 F100\nG2 X9 Y0 R4\nG91 G1 X1\nG90 G0 Z10\n"


def _moves(text, dialect="fanuc", frame=FRAME):
    return [b for b in blocks(text, dialect, frame=frame) if b.motion not in (Motion.STOP, Motion.EVENT)]


@settings(max_examples=30, deadline=None)
@given(st.tuples(*[st.floats(-500, 500, allow_nan=False)] * 3), st.sampled_from(["fanuc", "linuxcnc", "sinumerik"]))
def test_g54_shifts_every_point(offset, dialect):
    text = PROGRAM if dialect != "sinumerik" else PROGRAM.replace("G21 ", "").replace(" R4", " CR=4")
    plain = _moves(text, dialect, MachineFrame())
    shifted = _moves(text, dialect, MachineFrame({"G54": offset}))
    assert len(plain) == len(shifted)
    for a, b in zip(plain[1:], shifted[1:]):  # the first move starts at the machine's start position
        np.testing.assert_allclose(np.subtract(b.end_mm, a.end_mm), offset, atol=1e-9)
        np.testing.assert_allclose(np.subtract(b.start_mm, a.start_mm), offset, atol=1e-9)
    arc_a, arc_b = plain[2].arc, shifted[2].arc
    assert arc_a.radius_mm == arc_b.radius_mm


def test_select_g55_and_g500_and_zero_by_default():
    ends = [b.end_mm for b in _moves("G0 X1 Y1 Z1\nG55 X1\nG59 X0 Y0 Z0")]
    assert ends == [(101.0, 201.0, -49.0), (11.0, 201.0, -49.0), (-1.0, -2.0, -3.0)]
    sin = [b.end_mm for b in _moves("G0 X1 Y1 Z1\nG500 X1\nG54 X2", "sinumerik")]
    assert sin == [(101.0, 201.0, -49.0), (1.0, 201.0, -49.0), (102.0, 201.0, -49.0)]
    assert [b.end_mm for b in _moves("G55 G0 X1 Y1 Z1", frame=MachineFrame())] == [(1.0, 1.0, 1.0)]


def test_g10_l2_then_g54():
    text = "G0 X1 Y1 Z1\nG10 L2 P1 X7 Y8 Z9\nX2\nG10 L2 P3 X-5\nG56 X0\nG91 G10 L2 P3 X1\nG90 X0\nG10 L1 P1 R5"
    got = _moves(text, frame=MachineFrame())
    # G10 makes no move; the active G54 changes at once (the axes not programmed stay where they
    # are); G56 = P3; G91 adds
    assert [b.end_mm for b in got] == [(1.0, 1.0, 1.0), (9.0, 1.0, 1.0), (-5.0, 1.0, 1.0), (-4.0, 1.0, 1.0)]
    bad = errors("G10 L2 P7 X1", "fanuc")
    assert "P1 … P6" in bad[0].message and bad[0].loc.line == 1


def test_trans_and_g92_stay_on_top_of_the_work_offset():
    sin = [b.end_mm for b in _moves("G0 X0 Y0 Z0\nTRANS X5\nG0 X0\nG55 X0", "sinumerik")]
    assert sin == [(100.0, 200.0, -50.0), (105.0, 200.0, -50.0), (15.0, 200.0, -50.0)]
    iso = [b.end_mm for b in _moves("G0 X0 Y0 Z0\nG92 X10\nG0 X10\nX0\nG92.1 X0")]
    assert iso == [(100.0, 200.0, -50.0), (100.0, 200.0, -50.0), (90.0, 200.0, -50.0), (100.0, 200.0, -50.0)]


def test_g28_reaches_home_in_machine_coordinates_via_the_intermediate_point():
    got = _moves("G0 X1 Y1 Z1\nG91 G28 Z0\nG90 G28 X5 Y5\nG1 X0 F100")
    assert [(b.line, b.motion, b.end_mm) for b in got] == [
        (1, Motion.RAPID, (101.0, 201.0, -49.0)),
        (2, Motion.RAPID, (101.0, 201.0, -49.0)),  # G91 Z0: the intermediate point is here
        (2, Motion.RAPID, (101.0, 201.0, 250.0)),  # then Z to home, X and Y stay
        (3, Motion.RAPID, (105.0, 205.0, 250.0)),  # intermediate X5 Y5 in G54
        (3, Motion.RAPID, (400.0, 300.0, 250.0)),
        (4, Motion.LINEAR, (100.0, 300.0, 250.0)),  # G28 keeps the modal motion (G1 here)
    ]
    # a real path length: the Z move of 299 mm
    assert np.linalg.norm(np.subtract(got[2].end_mm, got[2].start_mm)) == pytest.approx(299.0)


def test_g30_g53_and_linuxcnc_g28_without_axes():
    got = _moves("G0 X1 Y1 Z1\nG30 P2 Z0\nG1 F100 X3\nG53 X0 Y0\nG91 G53 Z7\nG90 X1")
    assert [b.end_mm for b in got] == [(101.0, 201.0, -49.0), (101.0, 201.0, -50.0), (101.0, 201.0, 3.0),
                                       (103.0, 201.0, 3.0), (0.0, 0.0, 3.0), (0.0, 0.0, 7.0), (101.0, 0.0, 7.0)]
    assert got[4].motion is Motion.RAPID and got[6].motion is Motion.LINEAR  # G53 moves at rapid, once
    assert "P2" in errors("G30 P3 Z0", "fanuc")[0].message
    lcnc = _moves("G0 X1 Y1 Z1\nG28", "linuxcnc")
    assert lcnc[-1].end_mm == (400.0, 300.0, 250.0) and lcnc[-1].start_mm == (101.0, 201.0, -49.0)
    sin = _moves("G0 X1 Y1 Z1\nSUPA G0 X0 Y0", "sinumerik")
    assert sin[-1].end_mm == (0.0, 0.0, -49.0)
