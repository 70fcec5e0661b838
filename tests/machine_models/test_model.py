"""Tests of machine_models.model: loading, strict validation, overrides, round trips, CLI."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.errors import CncError, MachineConfigError
from machine_models import (
    AXIS_NAMES,
    AxisLimits,
    ControllerParams,
    CycleTimes,
    DriveParams,
    MachineModel,
    kv_from_m_min_per_mm,
    kv_to_m_min_per_mm,
    list_machines,
    load_machine,
    machine_from_dict,
    parse_override,
)

KX10_PATH = Path(__file__).resolve().parents[2] / "machine_models" / "kx10.toml"
KX10_TEXT = KX10_PATH.read_text(encoding="utf-8")


def variant(tmp_path: Path, old: str, new: str, name: str = "kx10.toml") -> Path:
    """A copy of kx10.toml with the first occurrence of ``old`` replaced by ``new``."""
    assert old in KX10_TEXT, old
    path = tmp_path / name
    path.write_text(KX10_TEXT.replace(old, new, 1), encoding="utf-8")
    return path


def config_error(*args, **kwargs) -> str:
    with pytest.raises(MachineConfigError) as info:
        load_machine(*args, **kwargs)
    return str(info.value)


# -- loading ---------------------------------------------------------------------------


def test_kx10_loads_by_name_with_documented_values():
    m = load_machine("kx10")
    assert isinstance(m, MachineModel)
    assert m.name == "kx10"
    assert Path(m.source) == KX10_PATH
    assert m.controller.ipo_cycle_s == 0.002
    assert m.ipo_cycle_s == m.controller.ipo_cycle_s
    assert m.controller.compress_pos_tol_mm == 0.01
    assert m.controller.max_accel_ovl_factor == 1.2
    assert m.controller.cspline_window == 8
    assert m.controller.bspline_knots in ("uniform", "chord", "centripetal")
    assert 0.0 <= m.controller.curv_effect_on_path_accel < 1.0
    assert m.controller.feed_override == 1.0
    assert m.start_mm == (0.0, 0.0, 0.0)
    for axis in m.axes:
        assert isinstance(axis, AxisLimits)
        assert axis.min_mm < 0.0 < axis.max_mm
        assert m.controller.rapid_feed_mm_s <= axis.max_velocity_mm_s
    for drive in m.drives:
        assert isinstance(drive, DriveParams)
        assert 1.0 <= drive.kv_m_min_mm <= 3.0  # DOMAIN.md §4 typical range
        assert drive.damping > 1.0  # no overshoot
        # FFWON symmetrisation matched to the speed loop (MD32810 estimate).
        assert drive.equivalent_speed_loop_time_s == drive.velocity_loop_time_constant_s == 0.002
    assert "kx10" in list_machines()


def test_load_by_path_str_and_path(tmp_path):
    path = variant(tmp_path, 'name = "kx10"', 'name = "copy"', name="copy.toml")
    for arg in (str(path), path):
        m = load_machine(arg)
        assert m.name == "copy"
        assert m.source == str(path)
    assert dataclasses.replace(load_machine(path), name="kx10", source="") == dataclasses.replace(
        load_machine("kx10"), source=""
    )


def test_model_is_frozen_with_slots_and_read_only_arrays():
    m = load_machine("kx10")
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.controller.ipo_cycle_s = 0.001  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.axes.x = m.axes.y  # type: ignore[misc]
    for obj in (m, m.controller, m.axes, m.axes.x, m.drives, m.drives.x):
        assert not hasattr(obj, "__dict__")
    arrays = m.axes.as_arrays()
    for key in ("max_velocity_mm_s", "max_accel_mm_s2", "max_jerk_mm_s3"):
        assert arrays[key].shape == (3,)
        assert arrays[key].dtype == float
        with pytest.raises(ValueError):
            arrays[key][0] = 1.0
    np.testing.assert_array_equal(arrays["max_accel_mm_s2"], [a.max_accel_mm_s2 for a in m.axes])


def test_every_kx10_value_carries_a_comment():
    """Each key line has an inline comment, or sits under a comment block (source or 'estimate')."""
    lines = KX10_TEXT.splitlines()
    exempt = {"name", "description"}
    for i, line in enumerate(lines):
        match = re.match(r"^([a-z_0-9]+)\s*=", line)
        if not match or match.group(1) in exempt:
            continue
        inline = "#" in line.split("=", 1)[1]
        above = i > 0 and lines[i - 1].startswith("#")
        assert inline or above, f"kx10.toml line {i + 1} has no comment: {line}"
    comments = " ".join(line for line in lines if "#" in line)
    assert comments.count("estimate") >= 10


def test_kv_conversion():
    assert kv_from_m_min_per_mm(1.0) == pytest.approx(16.6667, rel=1e-4)
    assert kv_to_m_min_per_mm(kv_from_m_min_per_mm(2.5)) == pytest.approx(2.5)


# -- error families -------------------------------------------------------------------


def test_unknown_key_suggests_the_near_key(tmp_path):
    path = variant(tmp_path, "max_accel_mm_s2 = 3000.0", "max_acel_mm_s2 = 3000.0")
    message = config_error(path)
    assert message == (
        f"{path}: [axes.x] max_acel_mm_s2: unknown key (did you mean 'max_accel_mm_s2'?)"
    )


def test_unknown_key_without_near_match_lists_known_keys(tmp_path):
    path = variant(tmp_path, "[axes.y]\n", "[axes.y]\nspindle = 1\n")
    message = config_error(path)
    assert "[axes.y] spindle: unknown key (known keys: max_velocity_mm_s," in message


def test_unknown_table_and_axis(tmp_path):
    path = variant(tmp_path, "[axes.z]", "[axes.w]")
    assert config_error(path).endswith("[axes] w: unknown key (known keys: x, y, z)")
    path = variant(tmp_path, "[controller]", "[controler]")
    assert config_error(path).endswith("controler: unknown key (did you mean 'controller'?)")
    path = variant(tmp_path, "[drives.z]", "[drives_z]")
    assert config_error(path).endswith("drives_z: unknown key (did you mean 'drives'?)")
    text = KX10_TEXT[: KX10_TEXT.index("[drives.z]")]
    (tmp_path / "short.toml").write_text(text, encoding="utf-8")
    assert config_error(tmp_path / "short.toml").endswith(
        "[drives] z: missing required key (table [drives.z])"
    )


def test_out_of_range_names_file_table_key_value_and_range(tmp_path):
    path = variant(tmp_path, "lookahead_blocks = 100", "lookahead_blocks = 0")
    assert config_error(path) == (
        f"{path}: [controller] lookahead_blocks = 0: must be between 1 and 10000"
    )
    path = variant(tmp_path, "ipo_cycle_s = 0.002", "ipo_cycle_s = 0.5")
    assert config_error(path).endswith(
        "[controller] ipo_cycle_s = 0.5: must be between 0.0001 and 0.05"
    )
    path = variant(tmp_path, "max_jerk_mm_s3 = 50000.0", "max_jerk_mm_s3 = -1.0")
    assert config_error(path).endswith("[axes.x] max_jerk_mm_s3 = -1.0: must be above 0")
    path = variant(tmp_path, "curv_effect_on_path_accel = 0.7", "curv_effect_on_path_accel = 1.0")
    assert config_error(path).endswith(
        "curv_effect_on_path_accel = 1.0: must be at least 0 and below 1"
    )
    path = variant(tmp_path, "feed_override = 1.0", "feed_override = 1.5")
    assert config_error(path).endswith("feed_override = 1.5: must be above 0 and at most 1.2")
    path = variant(tmp_path, "max_mm = 400.0", "max_mm = nan")
    assert config_error(path).endswith("[axes.x] max_mm = nan: must be a finite number")


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("lookahead_blocks = 100", 'lookahead_blocks = "100"',
         '[controller] lookahead_blocks = "100": must be an integer, got a string'),
        ("lookahead_blocks = 100", "lookahead_blocks = true",
         "[controller] lookahead_blocks = true: must be an integer, got a boolean"),
        ("lookahead_blocks = 100", "lookahead_blocks = 100.0",
         "[controller] lookahead_blocks = 100.0: must be an integer, got a float"),
        ("ipo_cycle_s = 0.002", 'ipo_cycle_s = "2 ms"',
         '[controller] ipo_cycle_s = "2 ms": must be a number, got a string'),
        ("ipo_cycle_s = 0.002", "ipo_cycle_s = false",
         "[controller] ipo_cycle_s = false: must be a number, got a boolean"),
        ("feedforward = true", "feedforward = 1",
         "[drives.x] feedforward = 1: must be true or false, got an integer"),
        ('bspline_knots = "chord"', 'bspline_knots = "cord"',
         "[controller] bspline_knots = \"cord\": must be one of 'uniform', 'chord', "
         "'centripetal' (did you mean 'chord'?)"),
        ("start_mm = [0.0, 0.0, 0.0]", "start_mm = [0.0, 0.0]",
         "start_mm = [0.0, 0.0]: must be an array of 3 finite numbers"),
        ("max_mm = 400.0", "max_mm = {a = 1}",
         "[axes.x] max_mm = {...}: must be a number, got a table"),
    ],
)
def test_wrong_types_are_errors(tmp_path, old, new, expected):
    message = config_error(variant(tmp_path, old, new))
    assert message.endswith(expected), message


def test_integer_is_accepted_for_a_float_key(tmp_path):
    path = variant(tmp_path, "max_path_jerk_mm_s3 = 40000.0", "max_path_jerk_mm_s3 = 40000")
    m = load_machine(path)
    assert m.controller.max_path_jerk_mm_s3 == 40000.0
    assert isinstance(m.controller.max_path_jerk_mm_s3, float)


def test_missing_required_key_is_named(tmp_path):
    path = variant(tmp_path, "kv_1_s = 30.0  ", "# removed  ")
    assert config_error(path).endswith(
        "[drives.x] kv_1_s: missing required key (a number, above 0 and at most 1000)"
    )
    path = variant(tmp_path, 'name = "kx10"\n', "")
    assert config_error(path).endswith("name: missing required key (a string)")


def test_optional_keys_take_their_documented_defaults(tmp_path):
    text = KX10_TEXT
    for key in ("curv_effect_on_path_accel", "curv_effect_on_path_jerk", "accel_split", "max_accel_ovl_factor", "bspline_knots",
                "cspline_window", "feed_override", "feedforward_gain", "start_mm"):
        text = re.sub(rf"^{key} = .*$", "", text, flags=re.M)
    path = tmp_path / "minimal.toml"
    path.write_text(text, encoding="utf-8")
    m = load_machine(path)
    assert m.controller.curv_effect_on_path_accel == 0.0
    assert m.controller.curv_effect_on_path_jerk == 0.0
    assert m.controller.accel_split == "exact"
    assert m.controller.max_accel_ovl_factor == 1.2
    assert m.controller.bspline_knots == "chord"
    assert m.controller.cspline_window == 8
    assert m.controller.feed_override == 1.0
    assert m.drives.y.feedforward_gain == 1.0
    assert m.start_mm == (0.0, 0.0, 0.0)


def test_equivalent_speed_loop_time_defaults_to_the_speed_loop(tmp_path):
    """Absent MD32810 analogue: matched to velocity_loop_time_constant_s, also under --set."""
    text = re.sub(r"^equivalent_speed_loop_time_s = .*$", "", KX10_TEXT, flags=re.M)
    path = tmp_path / "unmatched.toml"
    path.write_text(text, encoding="utf-8")
    m = load_machine(path, ["drives.y.velocity_loop_time_constant_s=0.004"])
    assert [d.equivalent_speed_loop_time_s for d in m.drives] == [0.002, 0.004, 0.002]
    assert all(isinstance(d.equivalent_speed_loop_time_s, float) for d in m.drives)
    assert load_machine("kx10", ["drives.x.equivalent_speed_loop_time_s=0"]).drives.x == (
        dataclasses.replace(m.drives.x, equivalent_speed_loop_time_s=0.0)
    )
    assert config_error("kx10", ["drives.z.equivalent_speed_loop_time_s=-0.001"]).endswith(
        "must be between 0 and 0.1"
    )
    # Direct construction: None (the default) = matched, negative or infinite rejected.
    base = dict(kv_1_s=30.0, feedforward=True, velocity_loop_time_constant_s=0.003)
    assert DriveParams(**base).equivalent_speed_loop_time_s == 0.003
    assert DriveParams(**base, equivalent_speed_loop_time_s=0.0).equivalent_speed_loop_time_s == 0
    for bad in (-1e-3, math.inf, math.nan):
        with pytest.raises(MachineConfigError, match="equivalent_speed_loop_time_s"):
            DriveParams(**base, equivalent_speed_loop_time_s=bad)


def test_toml_syntax_error_gives_file_line_and_column(tmp_path):
    path = variant(tmp_path, "lookahead_blocks = 100", "lookahead_blocks = = 100")
    line_no = KX10_TEXT.splitlines().index("lookahead_blocks = 100") + 1
    message = config_error(path)
    assert message.startswith(f"{path}:{line_no}:20: invalid TOML: Invalid value")
    assert message.splitlines()[1:] == ["    lookahead_blocks = = 100", "    " + " " * 19 + "^"]


def test_unreadable_inputs(tmp_path):
    assert config_error(tmp_path / "none.toml") == f"{tmp_path / 'none.toml'}: no such machine file"
    assert "is a directory" in config_error(str(tmp_path) + "/")
    (tmp_path / "bin.toml").write_bytes(b"name = \"\xff\"\n")
    assert "not UTF-8" in config_error(tmp_path / "bin.toml")
    message = config_error("kx1")
    assert "unknown machine 'kx1' (did you mean 'kx10'?)" in message


def test_cross_field_checks(tmp_path):
    path = variant(tmp_path, "min_mm = -300.0", "min_mm = 300.0")
    assert config_error(path).endswith(
        "[axes.y] min_mm = 300.0, max_mm = 300.0: min_mm must be below max_mm"
    )
    message = config_error("kx10", ["controller.rapid_feed_mm_s=600"])
    assert "rapid_feed_mm_s = 600.0: must be at most every axis' velocity" in message
    assert "(with --set controller.rapid_feed_mm_s=600)" in message
    message = config_error("kx10", ["controller.ipo_cycle_s=0.02"])
    assert "ipo_cycle_s = 0.02 is too long for [drives.x] kv_1_s = 30.0" in message
    message = config_error("kx10", ["drives.z.velocity_loop_time_constant_s=0.05"])
    assert message.startswith("kx10.toml: [drives.z] kv_1_s = 30.0, velocity_loop_time_constant_s")
    assert "must be at most 1" in message
    assert "must be 0 (global solve) or at least 4" in config_error(
        "kx10", ["controller.cspline_window=3"]
    )
    assert "start_mm[2] = 900.0: must be within [axes.z]" in config_error(
        "kx10", ["start_mm=[0, 0, 900]"]
    )


def test_error_is_a_cnc_error_with_source_and_where(tmp_path):
    path = variant(tmp_path, "max_jerk_mm_s3 = 50000.0", "max_jerk_mm_s3 = 0")
    with pytest.raises(CncError) as info:
        load_machine(path)
    assert isinstance(info.value, MachineConfigError)
    assert info.value.source == str(path)
    assert info.value.where == "[axes.x] max_jerk_mm_s3"
    assert info.value.render().startswith(f"error: {path}: [axes.x] max_jerk_mm_s3 = 0")


# -- overrides -------------------------------------------------------------------------


def test_overrides_are_applied_and_typed():
    m = load_machine(
        "kx10",
        [
            "controller.lookahead_blocks=10",
            "axes.x.max_accel_mm_s2=2500",
            "drives.y.feedforward=false",
            "controller.bspline_knots=centripetal",
            'description="test run"',
            "start_mm=[1, 2, -3]",
        ],
    )
    assert m.controller.lookahead_blocks == 10
    assert m.axes.x.max_accel_mm_s2 == 2500.0 and isinstance(m.axes.x.max_accel_mm_s2, float)
    assert m.axes.y.max_accel_mm_s2 == 3000.0
    assert m.drives.y.feedforward is False and m.drives.x.feedforward is True
    assert m.controller.bspline_knots == "centripetal"
    assert m.description == "test run"
    assert m.start_mm == (1.0, 2.0, -3.0)


def test_bad_override_key_suggests():
    message = config_error("kx10", ["axes.x.max_acel_mm_s2=2500"])
    assert message == (
        "kx10.toml: [axes.x] max_acel_mm_s2 (from --set axes.x.max_acel_mm_s2=2500): "
        "unknown key (did you mean 'max_accel_mm_s2'?)"
    )
    assert "axis (from --set axis.x.max_mm=1): unknown key (did you mean 'axes'?)" in config_error(
        "kx10", ["axis.x.max_mm=1"]
    )
    assert "controller.lookahead_blocks is a value, not a table" in config_error(
        "kx10", ["controller.lookahead_blocks.max=1"]
    )


def test_bad_override_value_is_checked_like_a_file_value():
    assert config_error("kx10", ["controller.lookahead_blocks=0"]) == (
        "kx10.toml: [controller] lookahead_blocks = 0 (from --set controller.lookahead_blocks=0): "
        "must be between 1 and 10000"
    )
    assert config_error("kx10", ["drives.y.feedforward=yes"]).endswith(
        'feedforward = "yes" (from --set drives.y.feedforward=yes): must be true or false, '
        "got a string"
    )
    assert "must be an integer, got a boolean" in config_error(
        "kx10", ["controller.lookahead_blocks=true"]
    )


@pytest.mark.parametrize("text", ["lookahead_blocks", "=3", "controller..x=1", "a b=1"])
def test_malformed_override(text):
    with pytest.raises(MachineConfigError, match="--set"):
        load_machine("kx10", [text])


def test_parse_override_values():
    assert parse_override(" controller.cspline_window = 10 ") == ("controller.cspline_window", 10)
    assert parse_override("a.b=2.5e3") == ("a.b", 2500.0)
    assert parse_override("a.b=false") == ("a.b", False)
    assert parse_override("a.b=chord") == ("a.b", "chord")
    assert parse_override('a.b="chord"') == ("a.b", "chord")
    assert parse_override("a=[0, 1, 2]") == ("a", [0, 1, 2])
    assert parse_override("a=1\nb = 2") == ("a", "1\nb = 2")  # no key injection


def test_overrides_must_be_a_sequence_of_strings():
    with pytest.raises(TypeError):
        load_machine("kx10", "controller.lookahead_blocks=10")  # type: ignore[arg-type]


def test_with_overrides_returns_a_validated_copy():
    base = load_machine("kx10")
    changed = base.with_overrides(["controller.feed_override=0.5", "drives.z.kv_1_s=40"])
    assert changed.controller.feed_override == 0.5
    assert changed.drives.z.kv_1_s == 40.0
    assert base.controller.feed_override == 1.0
    assert changed.source == base.source
    assert changed == load_machine("kx10", ["controller.feed_override=0.5", "drives.z.kv_1_s=40"])
    with pytest.raises(MachineConfigError, match=r"^kx10.toml: \[controller\] feed_override = 2"):
        base.with_overrides(["controller.feed_override=2"])
    assert base.with_overrides([]) == base


NUMERIC_KEYS = [
    f"{prefix}.{f.name}"
    for prefix, cls in [("controller", ControllerParams)]
    + [(f"axes.{a}", AxisLimits) for a in AXIS_NAMES]
    + [(f"drives.{a}", DriveParams) for a in AXIS_NAMES]
    + [("cycle", CycleTimes)]
    for f in dataclasses.fields(cls)
    if f.type in ("float", "int", "float | None")
]

override_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(min_value=-1e4, max_value=1e5).map(repr),
    st.integers(min_value=-10**30, max_value=10**30).map(str),
    st.integers(min_value=-5, max_value=20000).map(str),
    st.booleans().map(lambda b: "true" if b else "false"),
    st.text(max_size=8),
)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.lists(st.tuples(st.sampled_from(NUMERIC_KEYS), override_values), min_size=1, max_size=3))
def test_random_numeric_overrides_load_or_raise_machine_config_error(pairs):
    # controller (13: curv_effect_on_path_jerk, MD20603, joined), axes (7: rapid_mm_s joined), drives, [cycle] (9: spindle_settle_s joined)
    assert len(NUMERIC_KEYS) == 13 + 3 * 7 + 3 * 4 + 9
    overrides = [f"{key}={value}" for key, value in pairs]
    try:
        m = load_machine("kx10", overrides)
    except MachineConfigError as exc:
        assert str(exc).startswith("kx10.toml: ")
        return
    for key, _ in pairs:
        table, name = key.rsplit(".", 1)
        obj = m
        for part in table.split("."):
            obj = getattr(obj, part)
        assert math.isfinite(getattr(obj, name))


# -- round trips -----------------------------------------------------------------------


def test_to_dict_is_json_able_and_has_the_toml_layout():
    m = load_machine("kx10")
    d = m.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert d == tomllib.loads(KX10_TEXT)  # kx10.toml spells every key
    assert set(d["axes"]) == set(AXIS_NAMES) and set(d["drives"]) == set(AXIS_NAMES)


def test_round_trip_through_toml_gives_an_equal_model(tmp_path):
    overrides = ["axes.y.max_jerk_mm_s3=12345.678", 'description="quote \\" and \\\\"']
    m = load_machine("kx10", overrides)
    assert m.description == 'quote " and \\'
    text = m.to_toml()
    assert tomllib.loads(text) == m.to_dict()
    path = tmp_path / "again.toml"
    path.write_text(text, encoding="utf-8")
    again = load_machine(path)
    assert dataclasses.replace(again, source=m.source) == m
    assert machine_from_dict(m.to_dict(), source=m.source) == m


def test_machine_from_dict_reports_its_source():
    d = load_machine("kx10").to_dict()
    d["controller"]["lookahead_blocks"] = -1
    with pytest.raises(MachineConfigError, match=r"^<test>: \[controller\] lookahead_blocks = -1"):
        machine_from_dict(d, source="<test>")


def test_accel_split_keys(tmp_path):
    """controller.accel_split: "exact" on the shipped machine, "md20602" by override, anything
    else refused naming the allowed values; MD20603 has the MD20602 range."""
    m = load_machine("kx10")
    assert m.controller.accel_split == "exact"
    assert 0.0 <= m.controller.curv_effect_on_path_jerk < 1.0
    m = load_machine("kx10", ["controller.accel_split=md20602", "controller.curv_effect_on_path_jerk=0.2"])
    assert m.controller.accel_split == "md20602" and m.controller.curv_effect_on_path_jerk == 0.2
    path = variant(tmp_path, 'accel_split = "exact"', 'accel_split = "adaptive"')
    assert "accel_split" in config_error(path) and "'md20602'" in config_error(path)
    path = variant(tmp_path, "curv_effect_on_path_jerk = 0.7", "curv_effect_on_path_jerk = 1.0")
    assert config_error(path).endswith("curv_effect_on_path_jerk = 1.0: must be at least 0 and below 1")
