"""compare(): one reference for all, E against the first program, the pool gives the sequential numbers."""

from __future__ import annotations

import pytest

from controller.study.comparison import compare


def test_er_is_measured_against_the_first_programs_points(programs):
    cmp = compare([str(p) for p in programs], workers=1)
    lin, bsp = cmp.metrics()
    assert lin["max_er_error_mm"] == pytest.approx(0.0, abs=1e-9)
    assert bsp["max_er_error_mm"] > 0.5  # the B-spline cuts the two right-angle corners
    # E of the spline against the linear path = its deviation from that same polyline here
    assert bsp["max_e_change_mm"] == pytest.approx(bsp["max_er_error_mm"], rel=1e-3)
    assert [r["metric"] for r in cmp.rows][0] == "cycle_time_s"


def test_parallel_and_sequential_agree(programs):
    one = compare([str(p) for p in programs], workers=1)
    two = compare([str(p) for p in programs], workers=2)
    for a, b in zip(one.metrics(), two.metrics()):
        assert a["cycle_time_s"] == b["cycle_time_s"] and a["max_er_error_mm"] == b["max_er_error_mm"]


def test_the_cam_reference_is_read_in_the_machines_frame(tmp_path):
    """With a work offset the simulated path is in machine coordinates; the CAM points of the
    first program must be too, or a G1 program would miss its own points by the offset."""
    prog = tmp_path / "g54.mpf"
    prog.write_text("G54 G1 X20 Y0 F3000\nX20 Y20\nX0 Y20\nM30\n")
    offset = ["work_offsets.G54=[30, -40, 5]"]
    cmp = compare([str(prog), str(prog)], overrides=offset, workers=1)
    for m in cmp.metrics():
        assert m["max_er_error_mm"] == pytest.approx(0.0, abs=1e-9)
