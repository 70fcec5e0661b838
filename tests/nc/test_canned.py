"""ISO drilling cycles expanded into moves."""

from __future__ import annotations

import pytest

from controller.nc import Motion
from controller.nc.canned import PECK_CLEARANCE_MM, CycleState, expand_hole
from tests.nc.reading import blocks, errors
from controller.nc.canned import REVERSAL


def test_drilling_cycle_g81_g98_absolute():
    bs = blocks("G0 X0 Y0 Z10\nG98 G81 X5 Y5 Z-2 R1 F60\nX8\nG80 X0", "fanuc")
    moves = [(b.motion, b.end_mm) for b in bs]
    hole = lambda x: [(Motion.RAPID, (x, 5, 10)), (Motion.RAPID, (x, 5, 1)), (Motion.LINEAR, (x, 5, -2)),
                      (Motion.RAPID, (x, 5, 10))]
    first = [(Motion.RAPID, (0, 0, 10))] * 2 + hole(5)  # the G0 block, then the cycle's move to clearance
    second = [(Motion.RAPID, (5, 5, 10))] + hole(8)[0:]
    assert moves == first + second + [(Motion.RAPID, (0, 5, 10))]  # G80: back to G0


def test_peck_cycle_g83_g99_and_dwell_g82():
    bs = blocks("G0 X0 Y0 Z5\nG99 G83 Z-3 R1 Q1.5 F60", "linuxcnc")
    zs = [round(b.end_mm[2], 3) for b in bs[1:]]
    # up to R (the clearance level with G99), peck to -0.5, back to R, down to -0.246, ...
    assert zs == [1, 1, -0.5, 1, -0.246, -2.0, 1, -1.746, -3, 1]
    (dwell,) = [b for b in blocks("G0 Z5\nG82 Z-1 R1 P0.5 F60", "linuxcnc") if b.motion is Motion.DWELL]
    assert dwell.dwell_s == 0.5


def test_cycle_needs_r_and_z():
    assert "needs R" in errors("G81 X1 Y1 F100", "fanuc")[0].message


def test_incremental_cycle_repeats_the_hole():
    bs = blocks("G0 X0 Y0 Z10\nG91 G81 X2 Z-3 R-5 L2 F60", "linuxcnc")
    bottoms = [b.end_mm for b in bs if b.motion is Motion.LINEAR]
    assert bottoms == [(2, 0, 2), (4, 0, 2)]  # R = 10 - 5, bottom = R - 3, two holes 2 mm apart


def test_expand_hole_g73_chip_break_retract():
    state = CycleState(initial_z=5.0)
    state.r, state.z, state.q = 1.0, -2.0, 1.0

    def make(motion, start, end, dwell_s=0.0, code=""):
        return (motion, end)

    moves = expand_hole("G73", state, (0.0, 0.0, 5.0), [0.0, 0.0], False, False, 0.0, 1.0, make)
    zs = [round(end[2], 6) for _, end in moves]
    assert zs == [5, 5, 1, 0, round(PECK_CLEARANCE_MM, 6), round(PECK_CLEARANCE_MM, 6), -1,
                  round(-1 + PECK_CLEARANCE_MM, 6), round(-1 + PECK_CLEARANCE_MM, 6), -2, 5]


def test_rigid_tapping_g84_moves_feed_down_reverse_feed_out():

    got = blocks("G21 G0 X0 Y0 Z10\nS500 M3\nG99 G84 X10 Y5 R2 Z-10 P250 F500\nG74 X20\nG80", "fanuc")
    moves = [(b.motion, b.end_mm, b.stop_code, b.dwell_s) for b in got if b.line == 3]
    assert moves == [
        (Motion.RAPID, (0.0, 0.0, 2.0), "", 0.0), (Motion.RAPID, (10.0, 5.0, 2.0), "", 0.0),  # G99: R
        (Motion.LINEAR, (10.0, 5.0, -10.0), "", 0.0),  # in at the tapping feed
        (Motion.DWELL, (10.0, 5.0, -10.0), "", 0.25),  # P250 ms
        (Motion.EVENT, (10.0, 5.0, -10.0), REVERSAL, 0.0),
        (Motion.LINEAR, (10.0, 5.0, 2.0), "", 0.0),  # out at the same feed
        (Motion.EVENT, (10.0, 5.0, 2.0), REVERSAL, 0.0),
        (Motion.RAPID, (10.0, 5.0, 2.0), "", 0.0),  # G99: the clearance level is R
    ]
    assert not [w for w in got if w.motion is Motion.STOP]
    assert all(b.feed_mm_s == 500 / 60 for b in got if b.line == 3)
    # G74 keeps R, Z and P (sticky) and moves the same way
    assert [b.motion for b in got if b.line == 4] == [b[0] for b in moves]


def test_tapping_feed_per_revolution_is_the_pitch():
    got = blocks("G21 G95 S600 M3\nG0 X0 Y0 Z5\nG84 X0 Y0 R1 Z-6 F1.25", "fanuc")
    feeds = {b.feed_mm_s for b in got if b.motion is Motion.LINEAR}
    assert feeds == {1.25 * 600 / 60}  # pitch 1.25 mm/rev at 600 rpm: 12.5 mm/s


def test_sinumerik_cycle84_taps_at_the_current_position():

    got = blocks("G0 X10 Y5 Z20\nS800 M3\nCYCLE84(20, 0, 2, -12, , 0.5, 3, , 1.25, 0, 400, 800)\nG0 X30")
    moves = [(b.motion, b.end_mm, b.stop_code, b.dwell_s, b.feed_mm_s) for b in got if b.line == 3]
    feed_in, feed_out = 400 * 1.25 / 60, 800 * 1.25 / 60  # SST and SST1 x PIT
    assert [m[:4] for m in moves] == [
        (Motion.RAPID, (10.0, 5.0, 2.0), "", 0.0),  # RFP + SDIS
        (Motion.LINEAR, (10.0, 5.0, -12.0), "", 0.0),  # to DP
        (Motion.DWELL, (10.0, 5.0, -12.0), "", 0.5),
        (Motion.EVENT, (10.0, 5.0, -12.0), REVERSAL, 0.0),
        (Motion.LINEAR, (10.0, 5.0, 2.0), "", 0.0),
        (Motion.EVENT, (10.0, 5.0, 2.0), REVERSAL, 0.0),
        (Motion.RAPID, (10.0, 5.0, 20.0), "", 0.0),  # RTP
    ]
    assert moves[1][4] == pytest.approx(feed_in) and moves[4][4] == pytest.approx(feed_out)
    # a thread size M8 (MPIT 8: 1.25 mm), the depth from RFP (DPR), the speed from S
    m8 = [b for b in blocks("G0 X0 Y0 Z5\nS600 M3\nCYCLE84(5, 1, 1, , 10, , 3, 8)") if b.motion is Motion.LINEAR]
    assert [b.end_mm[2] for b in m8] == [-9.0, 2.0] and m8[0].feed_mm_s == pytest.approx(600 * 1.25 / 60)
    assert "pitch" in errors("S600 M3\nCYCLE84(5, 1, 1, -3)")[0].message
    # MCALL CYCLE84 (a modal call) is not simulated: no moves at the MCALL line
    mcall = blocks("G0 X0 Y0 Z5\nS600 M3\nMCALL CYCLE84(5, 1, 1, -3, , , 3, , 1)")
    assert [b.line for b in mcall if b.motion is not Motion.STOP] == [1]
