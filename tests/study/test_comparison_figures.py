"""``critical_zones`` of a comparison: the worst zones of every program on the common
reference, so a linear (zero-Er) baseline gives meaningful zones."""

import numpy as np
import pytest

from controller.analysis import ErrorProfile
from controller.study.comparison import RunDigest
from controller.study.comparison_figures import critical_zones


def _digest(name, peaks):
    s = np.linspace(0.0, 100.0, 10_001)
    e = np.full(s.size, 1e-15)  # numerically zero, like the CAM program's own Er
    for centre, height in peaks:
        e = e + height * np.exp(-(((s - centre) / 0.2) ** 2))
    er = ErrorProfile(s, e, (s // 1).astype(int), s + 0.01)  # ref_s close to s, not equal
    path = np.column_stack([s, 0 * s, 0 * s])
    return RunDigest(name, {}, s, path, (s // 1).astype(int), er, (s, s, s, np.zeros(s.size, int)))


def test_zones_come_from_every_program_not_only_the_baseline():
    runs = [_digest("linear", []), _digest("bspline", [(20.0, 0.2), (70.0, 0.05)]),
            _digest("cspline", [(50.0, 0.1), (70.2, 0.08)])]
    zones = critical_zones(runs)
    # the linear program's own worst zones (Er ~1e-15 mm) are left out; the others' are kept
    assert [z.found_in for z in zones][:2] == [("bspline",), ("cspline",)]
    peaks = [0.5 * (z.ref_lo_mm + z.ref_hi_mm) for z in zones]
    for expected in (20.01, 50.01, 70.1):  # the 70 and 70.2 peaks overlap: one merged zone
        assert min(abs(p - expected) for p in peaks) < 0.5
    merged = [z for z in zones if abs(0.5 * (z.ref_lo_mm + z.ref_hi_mm) - 70.1) < 0.5]
    assert len(merged) == 1 and set(merged[0].found_in) == {"bspline", "cspline"}
    for z in zones:  # the values: every program's largest Er on the zone's reference range
        for run, value in zip(runs, z.er_mm):
            sel = (run.er.ref_s_mm >= z.ref_lo_mm) & (run.er.ref_s_mm <= z.ref_hi_mm)
            assert value == pytest.approx(run.er.error_mm[sel].max())
        assert z.er_mm[0] < 1e-12 < max(z.er_mm)
    assert [max(z.er_mm) for z in zones] == sorted((max(z.er_mm) for z in zones), reverse=True)
    assert zones[0].er_mm[1] == pytest.approx(0.2, rel=1e-3)



@pytest.mark.parametrize("workers", [1, 2])
def test_compare_progress_counts_the_programs(workers):
    from controller.study.comparison import compare

    calls = []
    cmp = compare(["programs/testpiece_linear.mpf", "programs/testpiece_bspline.mpf"], "kx10", workers=workers,
                  progress=lambda done, total: calls.append((done, total)))
    assert calls == [(1, 2), (2, 2)] and len(cmp.runs) == 2
