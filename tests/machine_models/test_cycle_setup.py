"""The machine cycle table ``[cycle]``, the setup (work offsets, reference positions) and the
per-axis rapid rates of the machine model."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.errors import MachineConfigError
from machine_models import CycleTimes, Setup, load_machine, machine_from_dict


def _without_cycle_and_setup():
    data = load_machine("kx10").to_dict()
    for key in ("cycle", "work_offsets", "home_mm", "g30_mm"):
        data.pop(key, None)
    return data


def test_defaults_are_no_time_and_zero_offsets():
    m = machine_from_dict(_without_cycle_and_setup())
    assert m.cycle == CycleTimes() and m.setup == Setup()
    assert m.cycle.tool_change_s == 0.0 and m.cycle.spindle_accel_rpm_s is None and not m.cycle.optional_stop
    assert m.setup.offset_mm("G54") == (0.0, 0.0, 0.0) and m.setup.home_mm == (0.0, 0.0, 0.0)
    assert m.axis_rapid_mm_s == (m.controller.rapid_feed_mm_s,) * 3
    assert m.controller.rapid_mode == "interpolated"
    # a model without the new tables writes none of them back
    assert not {"cycle", "work_offsets", "home_mm", "g30_mm"} & set(m.to_dict())


def test_kx10_cycle_times_are_estimates_and_round_trip():
    m = load_machine("kx10")
    assert m.cycle.tool_change_s > 0 and m.cycle.spindle_accel_rpm_s > 0 and not m.cycle.optional_stop
    text = (m.source and open(m.source, encoding="utf-8").read())
    section = text[text.index("[cycle]"):]
    for line in section.splitlines()[1:]:
        if "=" in line and not line.startswith("#"):
            assert "estimate" in line or "switch" in line or "not counted" in line, line
    again = machine_from_dict(m.to_dict())
    assert again.cycle == m.cycle and again.setup == m.setup


def test_work_offsets_by_override_and_unknown_names():
    m = load_machine("kx10", ["work_offsets.G55=[10, -20, 5.5]", "home_mm=[1, 2, 3]", "g30_mm=[4, 5, 6]"])
    assert m.setup.offset_mm("G55") == (10.0, -20.0, 5.5) and m.setup.offset_mm("G54") == (0.0, 0.0, 0.0)
    assert (m.setup.home_mm, m.setup.g30_mm) == ((1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    with pytest.raises(MachineConfigError, match=r"\[work_offsets\] G45.*did you mean"):
        load_machine("kx10", ["work_offsets.G45=[1, 2, 3]"])
    with pytest.raises(MachineConfigError, match="array of 3"):
        load_machine("kx10", ["work_offsets.G54=[1, 2]"])
    with pytest.raises(MachineConfigError, match=r"\[cycle\] tool_chang_s.*did you mean 'tool_change_s'"):
        load_machine("kx10", ["cycle.tool_chang_s=3"])
    with pytest.raises(MachineConfigError, match=r"\[cycle\] tool_change_s"):
        load_machine("kx10", ["cycle.tool_change_s=-1"])


def test_axis_rapid_rate_checks():
    with pytest.raises(MachineConfigError, match="rapid_mm_s"):
        load_machine("kx10", ["axes.x.rapid_mm_s=600"])  # above the axis' max velocity
    with pytest.raises(MachineConfigError, match="rapid_mode"):
        load_machine("kx10", ["controller.rapid_mode=fast"])


def test_interpolated_rapid_speed_analytic():
    m = load_machine("kx10", ["axes.x.rapid_mm_s=200", "axes.y.rapid_mm_s=400", "controller.rapid_feed_mm_s=300"])
    t = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.8, 0], [0, 0, -1.0]])
    v = m.rapid_speed_mm_s(t)
    # x alone: its rate 200; y alone: 400 capped by the path rate 300; z: its default (the path rate)
    # 0.6/0.8: min(200/0.6, 400/0.8) = 333.3, capped to 300
    np.testing.assert_allclose(v, [200.0, 300.0, 300.0, 300.0, 300.0])
    dog = m.with_overrides(["controller.rapid_mode=dog_leg"])
    np.testing.assert_allclose(dog.rapid_speed_mm_s(t), [200.0, 400.0, 300.0, min(200 / 0.6, 400 / 0.8), 300.0])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 1e-3),
       st.lists(st.floats(10, 500), min_size=3, max_size=3))
def test_rapid_speed_keeps_every_axis_at_or_below_its_rate(direction, rates):
    m = load_machine("kx10", [f"axes.{a}.rapid_mm_s={r!r}" for a, r in zip("xyz", rates)]
                     + ["controller.rapid_mode=dog_leg"])
    t = np.asarray(direction) / np.linalg.norm(direction)
    v = float(m.rapid_speed_mm_s(t[None, :])[0])
    axis_speed = np.abs(t) * v
    assert np.all(axis_speed <= np.asarray(rates) * (1 + 1e-12))
    assert np.any(np.isclose(axis_speed, rates, rtol=1e-12))  # one axis runs at its rate
