"""Error measures: Er both ways at a filleted corner, zones, contour vs following error."""

from __future__ import annotations

import numpy as np
import pytest

from controller.nearest import Curve
from controller.analysis.error_profiles import (
    ErrorProfile, compensation_change, contour_error, deviation_profile, error_stats, find_zones, following_error,
    total_error, zone_comparison,
)


def fillet_path(radius_mm: float, n: int = 4001) -> Curve:
    """Legs y = 0 (x from -10 to -r) and x = 0 (y from r to 10) joined by a quarter circle."""
    centre = np.array([-radius_mm, radius_mm, 0.0])
    leg = 10.0 - radius_mm
    arc = 0.5 * np.pi * radius_mm
    total = 2 * leg + arc

    def evaluate(s):
        s = np.atleast_1d(np.asarray(s, float))
        out = np.zeros((s.size, 3))
        first, mid = s < leg, (s >= leg) & (s <= leg + arc)
        out[first] = np.column_stack([-10.0 + s[first], 0 * s[first], 0 * s[first]])
        phi = -0.5 * np.pi + (s[mid] - leg) / radius_mm
        out[mid] = centre + radius_mm * np.column_stack([np.cos(phi), np.sin(phi), 0 * phi])
        last = s > leg + arc
        out[last] = np.column_stack([0 * s[last], radius_mm + s[last] - leg - arc, 0 * s[last]])
        return out

    s = np.linspace(0.0, total, n)
    line = np.where(s < leg + arc / 2, 1, 2)
    return Curve.from_samples(s, evaluate(s), line, evaluate)


CAM = Curve.from_points([[-10.0, 0, 0], [0.0, 0, 0], [0.0, 10.0, 0]], [0, 1, 2])


def test_er_two_way_sees_the_corner_distance():
    r = 0.5
    er = deviation_profile(fillet_path(r), CAM)
    st = er.stats()
    # the corner point to the arc: r·√2 − r (the paper's |P1 Q|), not the arc to the legs
    assert st.max_mm == pytest.approx(r * (np.sqrt(2) - 1), abs=1e-6)
    fwd = deviation_profile(fillet_path(r), CAM, two_sided=False).stats()
    assert fwd.max_mm == pytest.approx(r * (1 - 1 / np.sqrt(2)), abs=1e-6)
    zone = st.worst_zones[0]
    assert zone.value_mm == pytest.approx(st.max_mm)
    assert zone.lines == (1, 2)
    assert zone.s_start_mm <= zone.s_peak_mm <= zone.s_end_mm
    assert abs(zone.s_peak_mm - (10 - r + 0.25 * np.pi * r)) < 1e-3


def test_compensation_change_between_two_fillets():
    e = compensation_change(fillet_path(0.5), fillet_path(0.2)).stats()
    assert e.max_mm == pytest.approx((0.5 - 0.2) * (np.sqrt(2) - 1), abs=1e-6)


def test_error_stats_of_a_known_profile():
    s = np.linspace(0, 100, 10_001)
    e = np.zeros_like(s)
    for centre, height in ((20.0, 0.3), (50.0, 1.0), (80.0, 0.6)):
        e = np.maximum(e, height * np.clip(1 - np.abs(s - centre), 0, None))
    line = (s // 10).astype(int) + 1
    st = error_stats(e, s, line, threshold_mm=0.1, n_zones=2)
    assert st.max_mm == pytest.approx(1.0)
    assert st.rms_mm == pytest.approx(np.sqrt(np.mean(e**2)))
    assert [z.value_mm for z in st.worst_zones] == pytest.approx([1.0, 0.6])
    assert st.worst_zones[0].lines == (5, 6)
    assert st.worst_zones[0].s_start_mm == pytest.approx(50 - 0.9, abs=0.011)
    assert st.worst_zones[0].s_end_mm == pytest.approx(50 + 0.9, abs=0.011)
    # weighted percentile: weights on the peak samples only
    w = (np.abs(s - 50) < 0.05).astype(float)
    assert error_stats(e, s, line, weights=w).p95_mm > 0.95


def test_zones_merge_across_small_gaps_and_cap_lines():
    s = np.arange(100, dtype=float)
    value = np.zeros(100)
    value[[10, 11, 13, 40, 41]] = [1, 2, 3, 5, 4]
    zones = find_zones(value, s, np.arange(100), 0.5, merge_gap_mm=2.5, max_lines=2)
    assert [(z.s_start_mm, z.s_end_mm, z.value_mm) for z in zones] == [(40, 41, 5), (10, 13, 3)]
    assert zones[1].lines == (12, 13)  # the two lines nearest the peak (s = 13)
    assert find_zones(np.zeros(5), np.arange(5.0), np.zeros(5, int), 0.0) == ()


def test_empty_profile_stats_are_nan():
    st = error_stats(np.zeros(0), np.zeros(0), np.zeros(0, int))
    assert np.isnan(st.max_mm) and st.worst_zones == ()


def test_contour_error_ignores_lag_along_the_path_following_error_does_not():
    t = np.arange(0, 1, 0.001)
    feed = 80.0
    s_cmd = feed * t
    cmd = np.column_stack([s_cmd, 0 * t, 0 * t])
    lag_mm = 0.8
    act = cmd - [lag_mm, 0, 0]
    line = np.ones(t.size, int)
    commanded = Curve.from_samples(s_cmd, cmd, line)
    contour = contour_error(act[100:], commanded, s_cmd[100:], line[100:]).stats()
    assert contour.max_mm < 1e-12
    fe = following_error(cmd, act, line)
    assert fe.max_abs_mm == pytest.approx((lag_mm, 0.0, 0.0))
    assert fe.rms_mm[0] == pytest.approx(lag_mm)


def test_contour_error_on_a_shrunk_circle():
    radius_mm, shrink_mm = 10.0, 0.004
    phi = np.linspace(0, 2 * np.pi, 20_000)
    s_cmd = radius_mm * phi

    def on(r, angle):
        return np.column_stack([r * np.cos(angle), r * np.sin(angle), 0 * angle])

    commanded = Curve.from_samples(s_cmd, on(radius_mm, phi), evaluate=lambda s: on(radius_mm, s / radius_mm))
    act = on(radius_mm - shrink_mm, np.maximum(phi - 0.01, 0.0))  # lagging and inside
    line = np.ones(phi.size, int)
    for window in (None, 1.0):
        c = contour_error(act, commanded, s_cmd, line, window_mm=window)
        assert np.max(np.abs(c.error_mm - shrink_mm)) < 1e-6
    # the lagging tool has not finished the circle yet: two-way, the missing 0.1 mm arc shows
    cam = Curve.from_points(on(radius_mm, phi))
    assert total_error(act, s_cmd, line, cam, two_sided=False).stats().max_mm == pytest.approx(shrink_mm, abs=1e-6)
    assert total_error(act, s_cmd, line, cam).stats().max_mm == pytest.approx(0.05, abs=2e-3)


def test_zone_comparison_matches_on_the_reference():
    before = deviation_profile(fillet_path(0.5), CAM)
    after = deviation_profile(fillet_path(0.1), CAM)
    zones = before.stats(n_zones=1).worst_zones
    (row,) = zone_comparison(before, after, zones)
    assert row.before_mm == pytest.approx(0.5 * (np.sqrt(2) - 1), abs=1e-6)
    assert row.after_mm == pytest.approx(0.1 * (np.sqrt(2) - 1), abs=1e-6)
    assert row.label == "zone 1" and row.lines == (1, 2)


def test_profile_validates_lengths():
    with pytest.raises(ValueError, match="error_mm"):
        ErrorProfile([0.0, 1.0], [0.0], [1, 1], [0.0, 1.0])


def test_merge_profiles_sorts_the_parts_by_s_stably():
    from controller.analysis.error_profiles import merge_profiles

    a = ([0.0, 2.0, 4.0], [0.1, 0.2, 0.3], [1, 2, 3], [0.0, 2.0, 4.0])
    b = (np.array([2.0, 1.0]), np.array([0.5, 0.6]), np.array([7, 8], np.int32), np.array([9.0, 8.0]))
    merged = merge_profiles([a, b])
    np.testing.assert_array_equal(merged.s_mm, [0.0, 1.0, 2.0, 2.0, 4.0])
    np.testing.assert_array_equal(merged.error_mm, [0.1, 0.6, 0.2, 0.5, 0.3])  # equal s: first part first
    np.testing.assert_array_equal(merged.line, [1, 8, 2, 7, 3])
    np.testing.assert_array_equal(merged.ref_s_mm, [0.0, 8.0, 2.0, 9.0, 4.0])
    assert merged.line.dtype == np.int64 and not merged.error_mm.flags.writeable


def test_compensation_change_is_local_on_retraced_paths_and_global_elsewhere():
    # 200 passes of a 10 mm line, the "compensated" one 2 µm above: E is 2 µm everywhere (each
    # pass against its own), and on a path that does not retrace E is the global deviation
    x = np.linspace(0.0, 10.0, 201)
    one = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    passes = np.vstack([one if k % 2 == 0 else one[::-1] for k in range(200)])
    original = Curve.from_points(passes)
    moved = Curve.from_points(passes + [0.0, 0.002, 0.0])
    e = compensation_change(original, moved)
    np.testing.assert_allclose(e.error_mm, 0.002, atol=1e-12)
    wavy = np.column_stack([x, 0.3 * np.sin(x), np.zeros_like(x)])
    a, b = Curve.from_points(wavy), Curve.from_points(wavy * [1.0, 1.01, 1.0] + [0.0, 0.001, 0.0])
    np.testing.assert_allclose(np.sort(compensation_change(a, b).error_mm), np.sort(deviation_profile(a, b).error_mm),
                               rtol=0, atol=1e-12)
