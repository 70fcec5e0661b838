"""Test piece generator: determinism, CAM tolerance by dense exact sampling, programs, geometry."""

from pathlib import Path

import numpy as np
import pytest

from controller import __version__
from controller.cli.testpiece import command_line
from controller.nc import Motion, SplineKind, read_program
from controller.nearest import Curve, project_to_polyline
from controller.study.testpiece import (
    MODES, PAPER_MAX_STEP_MM, TestPieceSpec, crease_corner_x_mm, make_testpiece, piece_spec, program_name,
    program_text, tool_tip_mm, write_programs,
)
from controller.path import build_path, interpolation_error
from machine_models import load_machine

REPO = Path(__file__).resolve().parents[2]
SHIPPED_COMMAND = command_line(0.025, 4800.0, "all", "programs")


@pytest.fixture(scope="module")
def piece():
    return make_testpiece()


def _cam_points_from_program(path) -> np.ndarray:
    """The finishing polyline of a program: from the spline start to the last CAM point."""
    blocks = read_program(path).blocks
    moves = [b for b in blocks if b.motion in (Motion.LINEAR, Motion.SPLINE)]
    # approach: G1 down, G1 along the lead-in; lead-out: the last G1 along X, then the retract
    body = moves[2:-2]
    return np.array([body[0].start_mm] + [b.end_mm for b in body])


def _exact_dense(spec: TestPieceSpec, step_mm: float) -> np.ndarray:
    """The exact tool path sampled every ≤ step_mm (passes and links), independently of the CAM grid."""
    x0, x1 = spec.x_range_mm
    parts = []
    for k in range(spec.passes):
        y = spec.y_start_mm + k * spec.stepover_mm
        x = np.linspace(x0, x1, int(np.ceil((x1 - x0) / step_mm)) + 1)
        parts.append(tool_tip_mm(spec, x, np.full_like(x, y)))
        x_edge = x1 if k % 2 == 0 else x0
        yy = np.linspace(y, y + spec.stepover_mm, int(np.ceil(spec.stepover_mm / step_mm)) + 1)
        if k + 1 < spec.passes:
            parts.append(tool_tip_mm(spec, np.full_like(yy, x_edge), yy))
    return np.vstack(parts)


def test_generation_is_deterministic_and_matches_the_shipped_programs(piece, tmp_path):
    again = make_testpiece()
    assert np.array_equal(piece.points_mm, again.points_mm)
    written = write_programs(tmp_path, TestPieceSpec(), MODES, SHIPPED_COMMAND, __version__)
    assert [p.name for p in written] == [program_name(m) for m in MODES]
    for p in written:
        assert p.read_bytes() == (REPO / "programs" / p.name).read_bytes(), p.name
    assert sorted(q.name for q in tmp_path.iterdir()) == sorted(p.name for p in written)  # no temp files left


def test_cam_tolerance_holds_on_the_written_points(piece, tmp_path):
    """Every exact tool-path point (dense, off the CAM grid) is within the tolerance of the polyline."""
    spec = piece.spec
    (tmp_path / "p.mpf").write_text(program_text(piece, "linear", "test", __version__))
    poly = _cam_points_from_program(tmp_path / "p.mpf")
    np.testing.assert_array_equal(poly, piece.points_mm)
    exact = _exact_dense(spec, 0.0047)
    deviation = project_to_polyline(exact, Curve.from_points(poly)).distance_mm
    assert deviation.max() <= spec.tolerance_mm
    assert deviation.max() > 0.5 * spec.tolerance_mm  # the tolerance is what shapes the curved zones
    # the CAM points lie on the exact path (up to the 0.1 µm rounding)
    on_path = tool_tip_mm(spec, poly[:, 0], poly[:, 1])
    assert np.abs(on_path[:, 2] - poly[:, 2]).max() <= 1e-4
    lengths = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    assert lengths.max() <= spec.max_step_mm + 1e-4


def test_a_tighter_tolerance_gives_more_points_and_still_holds():
    spec = TestPieceSpec(tolerance_mm=0.005, passes=2)
    piece = make_testpiece(spec)
    deviation = project_to_polyline(_exact_dense(spec, 0.0041), Curve.from_points(piece.points_mm)).distance_mm
    assert deviation.max() <= spec.tolerance_mm
    coarse = make_testpiece(TestPieceSpec(tolerance_mm=0.05, passes=2))
    assert len(piece.points_mm) > len(coarse.points_mm)


@pytest.mark.parametrize("mode, kind", [("linear", None), ("bspline", SplineKind.BSPLINE),
                                        ("cspline", SplineKind.CSPLINE)])
def test_programs_read_back_with_the_expected_blocks(piece, tmp_path, mode, kind):
    path = tmp_path / program_name(mode)
    text = program_text(piece, mode, "vcnc testpiece", __version__)
    path.write_text(text)
    prog = read_program(path)
    assert prog.dialect.value == "sinumerik"
    assert "G17 G90 G710 G94" in text and "SOFT G64" in text and f"(vcnc {__version__})" in text
    n = len(piece.points_mm)
    motions = [b.motion for b in prog.blocks]
    assert motions[0] is Motion.RAPID and motions[-1] is Motion.STOP
    if kind is None:
        assert motions.count(Motion.LINEAR) == n - 1 + 4 and Motion.SPLINE not in motions
        return
    spline = [b for b in prog.blocks if b.motion is Motion.SPLINE]
    assert len(spline) == n - 1 and all(b.spline.kind is kind for b in spline)
    assert spline[0].spline.starts_curve and not any(b.spline.starts_curve for b in spline[1:])
    assert spline[0].start_mm == tuple(piece.points_mm[0])
    last = prog.blocks.index(spline[-1])
    assert prog.blocks[last + 1].motion is Motion.LINEAR  # the spline is ended by G1
    assert np.array_equal(np.array([b.end_mm for b in spline]), piece.points_mm[1:])


def _turns(points: np.ndarray):
    m = np.diff(points, axis=0)
    m /= np.linalg.norm(m, axis=1)[:, None]
    angle = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", m[:-1], m[1:]), -1, 1)))
    bend_up = (m[1:] - m[:-1])[:, 2]  # > 0: the path turns upwards (concave), < 0: convex
    return angle, bend_up


def test_convex_and_concave_zones_and_tangency_discontinuities(piece):
    spec = piece.spec
    angle, bend_up = _turns(piece.points_mm)
    vertex = np.arange(1, len(piece.points_mm) - 1)
    corners = set(piece.corner_index.tolist())
    smooth = np.array([v not in corners for v in vertex])
    # convex and concave zones, both with real curvature (not rounding noise)
    assert (bend_up[smooth] < -1e-3).sum() > 100 and (bend_up[smooth] > 1e-3).sum() > 100
    assert angle[smooth].max() < 20.0
    # one crease corner per pass: a tangency discontinuity of ~50° between gently turning legs
    pts = piece.points_mm[1:-1]
    for k in range(spec.passes):
        on_pass = np.abs(pts[:, 1] - (spec.y_start_mm + k * spec.stepover_mm)) < 1e-9
        near_crease = np.abs(pts[:, 0] - spec.surface.crease_x(spec.y_start_mm + k * spec.stepover_mm)) < 3.0
        crease = vertex[on_pass & near_crease & (angle > 30.0)]
        assert len(crease) == 1 and crease[0] in corners
        v = crease[0]
        assert angle[v - 2] < 15.0 and angle[v] < 15.0  # its neighbours turn gently: a corner, not a curve
        # the exact path itself has the corner: tangents on both sides differ by > 30°
        xs = crease_corner_x_mm(spec, float(piece.points_mm[v, 1]))
        t = tool_tip_mm(spec, np.array([xs - 2e-3, xs, xs + 2e-3]), np.full(3, piece.points_mm[v, 1]))
        a, b = t[1] - t[0], t[2] - t[1]
        assert np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b))) > 30.0


# --- the paper-strength piece (CAM chords of several mm) ------------------------------------------

PAPER_COMMAND = command_line(0.025, 4800.0, "all", "programs", "paper")


@pytest.fixture(scope="module")
def paper_piece():
    return make_testpiece(piece_spec("paper"))


def test_paper_piece_is_deterministic_and_matches_the_shipped_programs(paper_piece, tmp_path):
    assert PAPER_COMMAND == "vcnc testpiece --piece paper --tolerance 0.025 --feed 4800 --mode all -o programs"
    assert piece_spec("paper") == TestPieceSpec(max_step_mm=PAPER_MAX_STEP_MM)
    assert piece_spec("standard") == TestPieceSpec()
    written = write_programs(tmp_path, piece_spec("paper"), MODES, PAPER_COMMAND, __version__, "paper")
    assert [p.name for p in written] == [f"testpiece_paper_{m}.mpf" for m in MODES]
    for p in written:
        assert p.read_bytes() == (REPO / "programs" / p.name).read_bytes(), p.name
    with pytest.raises(ValueError, match="piece"):
        piece_spec("nonsense")


def test_paper_piece_keeps_the_cam_tolerance_with_longer_chords(piece, paper_piece):
    spec = paper_piece.spec
    deviation = project_to_polyline(_exact_dense(spec, 0.0047), Curve.from_points(paper_piece.points_mm)).distance_mm
    assert deviation.max() <= spec.tolerance_mm
    chords = np.linalg.norm(np.diff(paper_piece.points_mm, axis=0), axis=1)
    standard = np.linalg.norm(np.diff(piece.points_mm, axis=0), axis=1)
    assert chords.max() <= PAPER_MAX_STEP_MM + 1e-4 and chords.max() > 2 * standard.max()
    assert len(paper_piece.points_mm) < len(piece.points_mm)
    # same part: the corners (crease and pass ends) are the same points
    np.testing.assert_array_equal(paper_piece.points_mm[paper_piece.corner_index],
                                  piece.points_mm[piece.corner_index])


@pytest.mark.parametrize("mode", ["bspline", "cspline"])
def test_paper_piece_has_larger_interpolation_errors(piece, paper_piece, mode, tmp_path):
    """Er (path against the CAM polyline) of the spline programs grows with the chords."""

    machine = load_machine("kx10")
    er = []
    for name, cam in (("standard", piece), ("paper", paper_piece)):
        prog = read_program(f"{name}.mpf", text=program_text(cam, mode, "test", __version__))
        er.append(interpolation_error(build_path(prog.blocks, machine)).max_mm)
    assert er[1] > 2 * er[0]
