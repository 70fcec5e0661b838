"""validate(): vcnc against logs made from vcnc's own simulation (error ≈ 0), the override replay end
to end, and the refusals (a log of another program, no complete run)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from controller.validation.compare import group_starts, validate
from controller.validation.shdr import LogError, find_runs, parse_shdr
from machine_models import load_machine
from tests.validation.synthetic import NIST, needs_nist, run_events, shdr_text, simulated_log
from controller.validation import compare
from controller.simulate import simulate
from controller.validation.calibrate import load_case, predicted_groups

PROGRAM = """%
O0001(SMALL)
G21
G0G17G90
T1M6
G0X10.Y5.S8000M3
Z2.
G1Z-1.F300.
G1X30.F1200.
G2X40.Y15.R10.
G1Y30.
X10.
G4P0.2
G0Z20.
M30
%
"""


@pytest.fixture
def program(tmp_path):
    path = tmp_path / "small.nc"
    path.write_text(PROGRAM)
    return path


def test_a_log_made_from_vcnc_itself_validates_with_zero_error(tmp_path, program):
    machine = load_machine("kx10")
    text, cycle = simulated_log(program, machine)
    log = tmp_path / "run.shdr"
    log.write_text(text)
    v = validate(program, [log], machine)
    ipo = machine.ipo_cycle_s  # the cycle time is rounded up to a whole IPO cycle, the line times are not
    assert v.predicted_cycle_time_s == cycle
    assert 0 <= v.predicted_cycle_time_s - v.measured_cycle_time_s < ipo
    assert abs(v.cycle_time_error_pct) < 100 * ipo / cycle
    assert np.allclose(v.group_measured_s, v.group_predicted_s, atol=1e-6)
    assert v.share_within_10pct == 1.0
    d = json.loads(json.dumps(v.to_dict()))  # JSON-able
    for name, row in d["by_category"].items():
        assert row["measured_s"] == pytest.approx(row["predicted_s"], abs=1e-5), name
    assert sum(r["measured_s"] for r in d["blocks"]) == pytest.approx(v.measured_cycle_time_s, abs=1e-6)
    assert {"measured_cycle_time_s", "predicted_cycle_time_s", "cycle_time_error_pct", "by_category",
            "blocks"} <= set(d)
    assert d["runs"][0]["used"] and not d["runs"][0]["replayed"]


def test_groups_are_the_lines_every_run_shows(tmp_path):
    a = find_runs(parse_shdr(shdr_text(run_events([(1, 3), (2, 5), (3, 8)], 4.0))))
    b = find_runs(parse_shdr(shdr_text(run_events([(1, 3), (2, 6), (3, 8)], 4.0))))
    assert group_starts(a + b, 9).tolist() == [0, 3, 8]


def test_the_override_replay_end_to_end(tmp_path, program):
    """The machine ran the whole program at 50 % feed override: replayed, vcnc matches the run made
    from the half-feed program; not replayed, it is off by the feed moves' share."""
    machine = load_machine("kx10")
    half = tmp_path / "half.nc"
    half.write_text(PROGRAM.replace("F300.", "F150.").replace("F1200.", "F600."))
    text, cycle = simulated_log(half, machine)
    log = tmp_path / "run.shdr"
    log.write_text(shdr_text([(0.0, "Feed_Override", 50)]) + text)
    replayed = validate(program, [log], machine)
    assert replayed.predicted_cycle_time_s == pytest.approx(cycle, abs=1e-9)
    assert abs(replayed.cycle_time_error_pct) < 100 * machine.ipo_cycle_s / cycle and replayed.compared[0].replayed
    assert np.allclose(replayed.group_measured_s, replayed.group_predicted_s, atol=1e-6)
    plain = validate(program, [log], machine, replay=False)
    assert plain.predicted_cycle_time_s < 0.8 * cycle and not plain.compared[0].replayed


def test_runs_cut_short_are_listed_not_used_and_alone_refused(tmp_path, program):
    machine = load_machine("kx10")
    text, cycle = simulated_log(program, machine)
    cut = "\n".join(text.splitlines()[:-1]) + "\n"  # no PROGRAM_COMPLETED
    only_cut = tmp_path / "cut.shdr"
    only_cut.write_text(cut)
    with pytest.raises(LogError, match="no complete run .* the log ends during the run"):
        validate(program, [only_cut], machine)
    both = tmp_path / "both.shdr"
    both.write_text(text + shdr_text([(1000.0, "Program_Status", "ACTIVE"), (1001.0, "Block_Number", 5)]))
    v = validate(program, [both], machine)
    assert len(v.runs) == 2 and len(v.compared) == 1
    assert any("cut short" in w for w in v.warnings)
    assert [r["used"] for r in v.to_dict()["runs"]] == [True, False]


def test_a_log_of_another_program_is_refused(tmp_path, program):
    log = tmp_path / "other.shdr"
    log.write_text(shdr_text(run_events([(1.0, 5), (2.0, 99)], 3.0)))
    with pytest.raises(LogError, match=r"other\.shdr:3: Block_Number 99 is beyond the 16 lines"):
        validate(program, [log], "kx10")
    log.write_text(shdr_text([(0.0, "Block_Number", 3)]))
    with pytest.raises(LogError, match="records no run"):
        validate(program, [log], "kx10")


@needs_nist
def test_nist_op2_measured_side_is_the_log_whatever_the_model():
    """The measured numbers come from the logs alone: two machine models give the same ones."""
    logs = sorted(NIST.glob("box_op2_front.run*.shdr.txt"))
    a = validate(NIST / "box_op2_front.NC", logs, "hurco_vmx24")  # kx10's travel is too small for its parks
    b = validate(NIST / "box_op2_front.NC", logs, "hurco_vmx24", overrides=["axes.x.max_accel_mm_s2=1500"])
    assert a.measured_cycle_time_s == b.measured_cycle_time_s
    assert np.array_equal(a.group_measured_s, b.group_measured_s)
    totals = sorted(r.total_s for r in a.runs)
    assert a.measured_cycle_time_s == totals[1]  # the median of three
    for c in a.compared:  # each run's categories add up to its time
        split = a.categories.split(c.measured_line_s)
        assert sum(split.values()) + c.run.unattributed_s == pytest.approx(c.run.total_s, abs=1e-9)
    cats = a.by_category()
    assert cats["tool_change"]["measured_s"] > 0 and cats["spindle"]["measured_s"] > 0


def test_the_models_own_split_is_given_when_its_metrics_have_one(monkeypatch, tmp_path, program):
    """Once the simulation reports cycle_time_by_category_s, by_category carries it as model_s."""

    real = compare.predict
    split = {"feed": 1.0, "rapid": 2.0, "tool_change": 3.0, "spindle": 4.0, "dwell": 5.0, "other": 6.0}

    def with_split(*args, **kwargs):
        p = real(*args, **kwargs)
        return dataclasses.replace(p, metrics={**p.metrics, "cycle_time_by_category_s": split})

    monkeypatch.setattr(compare, "predict", with_split)
    text, _ = simulated_log(program, load_machine("kx10"))
    log = tmp_path / "run.shdr"
    log.write_text(text)
    cats = validate(program, [log], "kx10").by_category()
    assert {name: row["model_s"] for name, row in cats.items()} == split


def test_validate_and_calibrate_build_the_path_in_the_machines_frame(tmp_path):
    """A G58 park is a move to the G58 work offset's frame, as in simulate: with G54 and G58 apart
    the park is long, and validate and calibrate time it as simulate does (machine coordinates)."""

    path = tmp_path / "park.nc"
    path.write_text("%\nG21\nG0G90G54X10.Y10.Z5.\nG1Z0.F600.\nX40.\nG0Z5.\nG90G58X0.Y0.\nM30\n%\n")
    base = load_machine("kx10")
    apart = base.with_overrides(["work_offsets.G54=[-300.0, -200.0, 0.0]", "work_offsets.G58=[300.0, 200.0, 0.0]"])
    text, _ = simulated_log(path, apart)
    log = tmp_path / "run.shdr"
    log.write_text(text)
    for machine in (base, apart):
        simulated = simulate(str(path), machine).metrics["cycle_time_s"]
        assert validate(path, [log], machine).predicted_cycle_time_s == simulated
        case = load_case(path, [log], machine)
        assert predicted_groups(case, machine).sum() == pytest.approx(simulated, abs=machine.ipo_cycle_s)
    park = np.hypot(600.0 - 40.0, 400.0 - 10.0)  # from (40, 10) - G54 to G58's zero, mm
    assert simulate(str(path), apart).metrics["cycle_time_s"] > simulate(str(path), base).metrics["cycle_time_s"] \
        + park / base.controller.rapid_feed_mm_s - 0.05
