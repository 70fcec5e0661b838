"""The shipped hurco_vmx24 machine model loads, and every value in it names its source."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from controller.validation.compare import validate
from machine_models import load_machine, machine_from_dict
from machine_models.model import list_machines
from tests.validation.synthetic import NIST, needs_nist

TOML = Path(__file__).resolve().parents[2] / "machine_models" / "hurco_vmx24.toml"
SOURCES = re.compile(r"NIST logs|estimate|fitted on", re.IGNORECASE)


def test_the_loader_accepts_it():
    assert "hurco_vmx24" in list_machines()
    m = load_machine("hurco_vmx24")
    assert m.name == "hurco_vmx24" and m.controller.rapid_feed_mm_s == 500.0


def test_every_value_names_its_source():
    """A key line has a source in its own comment or in the comment block just above it."""
    block: list[str] = []
    missing = []
    for number, line in enumerate(TOML.read_text().splitlines(), start=1):
        text = line.strip()
        if text.startswith("#"):
            block.append(text)
            continue
        if not text or text.startswith("["):
            block = [] if not text else block
            continue
        key, _, rest = text.partition("=")
        comment = rest.partition("#")[2]
        if key.strip() in ("name", "description"):
            continue
        if not SOURCES.search(comment) and not any(SOURCES.search(c) for c in block):
            missing.append(f"{number}: {text}")
    assert missing == []


def test_it_takes_overrides_and_round_trips():
    """It has no transition jerk (an optional key): overrides and the TOML dump must still work."""
    m = load_machine("hurco_vmx24")
    assert m.axes.x.transition_jerk_mm_s3 is None
    changed = m.with_overrides(["axes.x.max_accel_mm_s2=1500"])
    assert changed.axes.x.max_accel_mm_s2 == 1500 and changed.axes.x.transition_jerk_mm_s3 is None
    again = machine_from_dict(tomllib.loads(m.to_toml()))
    assert again.to_dict() == m.to_dict()


@needs_nist
@pytest.mark.parametrize("program", ["box_op2_front", "box_op3_back"])
def test_the_calibrated_model_predicts_the_nist_runs_within_2_percent(program):
    """Acceptance of issue 14: vcnc validate with hurco_vmx24 within 2 % of the measured median."""
    v = validate(NIST / f"{program}.NC", sorted(NIST.glob(f"{program}.run*.shdr.txt")), "hurco_vmx24")
    assert len(v.compared) == 3 and abs(v.cycle_time_error_pct) < 2.0
    cats = v.by_category()  # every event category is predicted, not only the moves
    assert all(cats[k]["predicted_s"] > 0 for k in ("feed", "rapid", "tool_change", "spindle", "other"))
