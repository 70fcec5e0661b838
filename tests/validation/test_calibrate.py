"""calibrate(): a known acceleration recovered from a log made with it; keys, bounds, the TOML written."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest

from controller.validation.calibrate import DIFF_STEP, CalibrationError, calibrate, fitted_toml, load_case, parse_fit_keys
from machine_models import load_machine, machine_from_dict
from tests.validation.synthetic import simulated_log

#: Moves with exact stops, long and fast enough that the axis acceleration is reached and held (kx10:
#: a²/J = 225 mm/s at a = 3000 mm/s² and the path jerk J = 40 m/s³; F24000 = 400 mm/s needs ~45 mm
#: per ramp), so the block times depend on it.
PROGRAM = """%
O0001
G21 G17 G90 G61
G0 X0 Y0
G1 X100. F24000.
Y100.
X0
Y0
X75. Y75.
G0 Z10.
X0 Y0
M30
%
"""
KX10 = Path(__file__).resolve().parents[2] / "machine_models" / "kx10.toml"


@pytest.fixture
def case_files(tmp_path):
    prog = tmp_path / "acc.nc"
    prog.write_text(PROGRAM)
    true = load_machine("kx10", [f"axes.{a}.max_accel_mm_s2=1500" for a in "xyz"])
    text, _ = simulated_log(prog, true)
    log = tmp_path / "acc.shdr"
    log.write_text(text)
    return prog, log


def test_a_known_acceleration_is_recovered(case_files):
    prog, log = case_files
    base = load_machine("kx10")  # 3000 mm/s²
    case = load_case(prog, [log], base)
    cal = calibrate([case], base, ["axes.*.max_accel_mm_s2"])
    (row,) = cal.rows()
    assert row["fitted"] == pytest.approx(1500.0, rel=1e-3)
    assert 0 < row["sigma"] < 0.01 * 1500 and not row["at_bound"]
    assert (row["lower"], row["upper"]) == (300.0, 30000.0)  # base ÷/× 10, all accepted by the model
    (res,) = cal.cases
    assert abs(res.error_after_pct) < abs(res.error_before_pct) / 100
    assert res.block_rms_after_s < res.block_rms_before_s / 100
    assert cal.fitted.axes.y.max_accel_mm_s2 == row["fitted"]
    text = cal.toml_text(KX10.read_text())
    model = machine_from_dict(tomllib.loads(text))
    assert [a.max_accel_mm_s2 for a in model.axes] == [row["fitted"]] * 3
    fitted_lines = [line for line in text.splitlines() if line.startswith("max_accel_mm_s2")]
    assert len(fitted_lines) == 3
    assert all("fitted on acc.nc (acc.shdr#1)" in line and "was 3000.0" in line for line in fitted_lines)
    assert "# MD32000 MAX_AX_VELO" in text  # the other values keep their sources


def test_fit_keys_and_their_bounds():
    base = load_machine("kx10")
    (k,) = parse_fit_keys(["controller.curv_effect_on_path_accel"], base)
    assert k.lower == pytest.approx(0.07) and k.upper < 1.0 and k.upper > 0.999  # the model's range is [0, 1)
    a, b = parse_fit_keys(["axes.x.max_jerk_mm_s3=1e4:1e5, controller.rapid_feed_mm_s"], base)
    assert (a.lower, a.upper, a.keys) == (1e4, 1e5, ("axes.x.max_jerk_mm_s3",))
    # rapid ≤ every axis' velocity: the model refuses more than 500
    assert b.upper == pytest.approx(500.0) and b.lower == pytest.approx(50.0)
    for bad, message in [("nosuch.key", "no key"), ("controller.lookahead_blocks", "not a continuous number"),
                         ("drives.x.feedforward", "not a continuous number"),
                         ("axes.x.max_accel_mm_s2=5:1", "LO must be below HI"),
                         ("axes.x.max_accel_mm_s2=-1:10", "does not accept"),
                         ("axes.x.max_accel_mm_s2=a", "bounds must be LO:HI"),
                         ("axes.x.max_accel_mm_s2,axes.*.max_accel_mm_s2", "twice")]:
        with pytest.raises(CalibrationError, match=message):
            parse_fit_keys([bad], base)


def test_the_toml_writer_adds_missing_keys_and_checks_the_result():
    text = "\n".join(line for line in KX10.read_text().splitlines()
                     if not line.startswith(("rounding_tolerance_mm", "transition_jerk_mm_s3")))
    assert machine_from_dict(tomllib.loads(text)).axes.z.transition_jerk_mm_s3 is None  # (a default)
    out = fitted_toml(text, {"controller.rounding_tolerance_mm": (0.02, "fitted on x"),
                             "axes.z.transition_jerk_mm_s3": (9.0e5, "fitted on y"),
                             "drives.y.feedforward": (False, "--set when calibrated")}, "test")
    model = machine_from_dict(tomllib.loads(out))
    assert model.controller.rounding_tolerance_mm == 0.02 and model.axes.z.transition_jerk_mm_s3 == 9.0e5
    assert model.drives.y.feedforward is False and model.axes.x.transition_jerk_mm_s3 is None
    assert "transition_jerk_mm_s3 = 900000.0  # fitted on y; was the default" in out
    with pytest.raises(CalibrationError, match="does not read back"):
        fitted_toml(text, {"controller.lookahead_blocks": (0, "bad")}, "test")


def test_a_key_the_times_do_not_depend_on_has_no_uncertainty(case_files):
    """The program has no arcs: the knee factor changes nothing there (G61 stops at every joint)."""
    prog, log = case_files
    base = load_machine("kx10")
    cal = calibrate([load_case(prog, [log], base)], base,
                    ["axes.*.max_accel_mm_s2", "controller.max_accel_ovl_factor"])
    accel, knee = cal.rows()
    assert accel["fitted"] == pytest.approx(1500.0, rel=1e-3) and accel["sigma"] < 0.01 * 1500
    assert knee["sigma"] == float("inf") and knee["fitted"] == knee["base"]
    assert "not determined by the block times" in cal.toml_text()


def test_a_hold_time_is_recovered_from_a_start_below_one_ipo_cycle_per_step(tmp_path):
    """A tool change of 5 s fitted from 0.5 s: a relative step of 1e-3 would be 0.25 IPO cycle (a
    hold is whole cycles), a zero slope that never moves the key; the step is at least
    HOLD_STEP_CYCLES cycles, so the fit finds it to within a cycle."""
    prog = tmp_path / "tc.nc"
    prog.write_text(PROGRAM.replace("G0 Z10.\n", "G0 Z10.\nT2 M6\n"))
    true = load_machine("kx10", ["cycle.tool_change_s=5"])
    text, _ = simulated_log(prog, true)
    log = tmp_path / "tc.shdr"
    log.write_text(text)
    base = load_machine("kx10", ["cycle.tool_change_s=0.5"])
    assert 0.5 * DIFF_STEP < base.ipo_cycle_s  # the plain relative step would not see the hold
    cal = calibrate([load_case(prog, [log], base)], base, ["cycle.tool_change_s"])
    (row,) = cal.rows()
    assert row["fitted"] == pytest.approx(5.0, abs=base.ipo_cycle_s) and math.isfinite(row["sigma"])
