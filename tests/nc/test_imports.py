"""Layout of the reader package (the rules for every package are in tests/test_layout.py): imports at
the top of each module, flow independent of the driver, the names other stages import."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import controller.nc

PACKAGE = Path(controller.nc.__file__).parent
MODULES = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__")


def _imports(name: str) -> list[tuple[str, str, bool]]:
    """(module, imported name or '', at module level) of every import of ``controller.nc.<name>``."""
    tree = ast.parse((PACKAGE / f"{name}.py").read_text())
    top = set(map(id, tree.body))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, "", id(node) in top) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module != "__future__":
            out += [(node.module, a.name, id(node) in top) for a in node.names]
    return out


@pytest.mark.parametrize("name", MODULES)
def test_no_function_local_imports(name):
    for module, _, at_top in _imports(name):
        assert at_top, f"{name} imports {module} inside a function"


def test_flow_does_not_import_the_interpreter_driver():
    flow = {m for m, _, _ in _imports("flow")}
    assert "controller.nc.interpreter" not in flow and "controller.nc.flow" in {m for m, _, _ in _imports("execute")}


def test_public_names_of_the_package():
    from controller.nc import (  # noqa: F401  (the names the other stages import)
        ArcData, Block, Compressor, Dialect, Dynamics, MachineFrame, Modal, Motion, NcProgram, NcWarning, PathMode, Plane,
        SplineBoundary, SplineData, SplineKind, Units, detect_dialect, iter_blocks, read_program,
    )

    assert set(controller.nc.__all__) == {
        "ArcData", "Block", "Compressor", "Dialect", "Dynamics", "MachineFrame", "Modal", "Motion", "NcProgram", "NcWarning",
        "PathMode", "Plane", "SplineBoundary", "SplineData", "SplineKind", "Units", "detect_dialect",
        "iter_blocks", "read_program"}
