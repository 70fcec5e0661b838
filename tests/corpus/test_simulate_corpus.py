"""The controller loop on real corpus programs: limits hold, the run ends at rest at the last point,
the cycle time is at least the nominal L/F time and at least the toppra bound."""

from __future__ import annotations

import numpy as np
import pytest

from controller.errors import CncError
from controller.nc import Motion, read_program
from controller.simulate import simulate
from tests.conftest import CORPUS, needs_corpus

SMALL = [
    "sinumerik/cead_arc.mpf", "sinumerik/cead_spline.mpf", "sinumerik/CAM_TEST.MPF",
    "linuxcnc/tort.ngc", "linuxcnc/G5.2_nurbs-xy.ngc", "linuxcnc/G5.2_trident-xy-yz-zx.ngc",
    "linuxcnc/G6.2_Curva_Farfalla_1.ngc", "linuxcnc/G5.1_tcdemo.ngc", "fanuc/NIST_MTC_BOX_OP2_Front.NC",
    "generic/cncjs_spaces.gcode", "sinumerik/cead_edge_cases.mpf", "linuxcnc/m98m99-05-loops.ngc",
    "sinumerik/ncplot7py_user_siemens_program.mpf", "linuxcnc/arcspiral.ngc",
]

#: Larger programs, simulated without the toppra reference (it takes 10-20 s on these, and
#: fails on a section of Cereal.ngc: ``controller.planner.reference``): every dynamic limit holds.
NO_REFERENCE = ["linuxcnc/Cereal.ngc", "linuxcnc/LHchips4.ngc", "fanuc/NIST_d2mi_827-9999-904_OP2.NC"]


#: Programs whose path leaves kx10's travel (program coordinates: their closing G53/G58 moves to
#: machine positions are read as program coordinates): simulated with allow_travel, and the
#: only violations are those positions, at these lines.
OUTSIDE_TRAVEL = {"fanuc/NIST_MTC_BOX_OP2_Front.NC": {1184}}


@needs_corpus
@pytest.mark.parametrize("name", SMALL)
def test_corpus_program_runs_within_limits(name):
    prog = read_program(CORPUS / name)
    try:
        result = simulate(prog, "kx10", reference=True, allow_travel=name in OUTSIDE_TRAVEL)
    except CncError as exc:  # a located, user-facing refusal is an acceptable outcome: pin it
        pytest.fail(f"{name}: {exc.render()}")
    m = result.metrics
    travel = [v for v in m["violations"] if v["quantity"] == "position"]
    assert {v["line"] for v in travel} == OUTSIDE_TRAVEL.get(name, set())
    assert len(travel) == len(m["violations"]), m["violations"]  # no dynamic limit violated
    assert m["limit_violations"] == sum(v["cycles"] for v in travel)
    traj = result.trajectory
    assert np.all(np.diff(traj.s_mm) >= -1e-12)
    last = [b for b in prog.blocks if b.motion is not Motion.STOP][-1].end_mm
    np.testing.assert_allclose(traj.pos_mm[-1], last, atol=1e-6)
    assert traj.feed_mm_s[-1] == 0.0
    assert m["cycle_time_s"] >= m["nominal_time_s"] * (1 - 1e-6)
    assert m["reference_time_s"] <= m["cycle_time_s"] * (1 + 1e-6)


@needs_corpus
@pytest.mark.parametrize("name", NO_REFERENCE)
def test_larger_corpus_program_keeps_every_dynamic_limit(name):
    prog = read_program(CORPUS / name)
    m = simulate(prog, "kx10", allow_travel=True).metrics
    dynamic = [v for v in m["violations"] if v["quantity"] != "position"]
    assert dynamic == []
    assert m["limit_violations"] == sum(v["cycles"] for v in m["violations"])
    assert m["cycle_time_s"] >= m["nominal_time_s"] * (1 - 1e-6)
