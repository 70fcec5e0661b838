"""The house rules of the code layout, checked on the import graph of ``controller`` and ``machine_models``.

* no import cycle between modules (function-local imports count: they run too);
* no module imports another module's private (``_name``) names;
* each stage imports only the stages below it (:data:`MAY_IMPORT`);
* importing a package loads no package it may not import (checked at run time too, in a fresh
  interpreter: a re-export or an import hook cannot hide a dependency);
* function-local imports only where they buy start-up time: the command modules (``vcnc --help``
  must not load scipy, matplotlib or the stages) and the few heavy, optional imports in
  :data:`LOCAL_IMPORTS`, each with a comment saying why;
* matplotlib is imported by the plotting modules only;
* every package's ``__init__`` docstring says its input, its output and what it must not import.

``python -m tests.test_layout`` prints the graph's violations without pytest.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("controller", "machine_models")

#: Which packages (first two name parts, e.g. ``controller.path``) each package may import, besides itself.
#: The shared modules at the root of ``controller`` (errors, units, io, perf, the version) are open to all.
SHARED = {"controller", "controller.errors", "controller.units", "controller.io", "controller.perf"}
MAY_IMPORT: dict[str, set[str]] = {
    "machine_models": set(),
    "controller.nearest": set(),
    "controller.nc": set(),
    "controller.path": {"controller.nearest", "controller.nc"},
    "controller.planner": {"controller.path", "controller.nearest", "controller.nc", "machine_models"},
    "controller.drives": {"machine_models"},
    "controller.ipo": {"controller.planner", "controller.drives", "machine_models"},
    "controller.analysis": {"controller.nearest", "controller.planner", "controller.path", "controller.nc",
                            "controller.ipo", "controller.drives", "machine_models"},
    "controller.compensation": {"controller.nearest", "controller.path", "controller.nc", "machine_models"},
    "controller.simulate": {"controller.nc", "controller.path", "controller.planner", "controller.ipo",
                            "controller.drives", "controller.analysis", "machine_models"},
    "controller.study": {"controller.simulate", "controller.compensation", "controller.analysis",
                         "controller.nearest", "controller.planner", "controller.path", "controller.nc",
                         "controller.ipo", "controller.drives", "machine_models"},
    "controller.validation": {"controller.simulate", "controller.analysis", "controller.nearest",
                              "controller.planner", "controller.path", "controller.nc", "controller.ipo",
                              "controller.drives", "machine_models"},
    "controller.cli": {"controller.validation", "controller.study", "controller.simulate", "controller.compensation",
                       "controller.analysis", "controller.nearest", "controller.planner", "controller.path",
                       "controller.nc", "controller.ipo", "controller.drives", "machine_models"},
}
#: The only modules that may import matplotlib (figures are built there, nowhere else).
PLOTTING = {
    "controller.analysis.plots", "controller.analysis.run_figures", "controller.analysis.path_figure",
    "controller.study.sweep_figures", "controller.study.paper_figures", "controller.study.comparison_figures",
    "controller.validation.figures",
}

#: Function-local imports outside the command line: (module, imported module) -> why.
LOCAL_IMPORTS = {
    ("controller.simulate", "controller.analysis.run_figures"): "matplotlib, only for SimulationResult.plot",
    ("controller.simulate", "controller.planner.reference"): "toppra, only with reference=True",
    ("controller.study.sweep_run", "distributed"): "optional Dask, only with --scheduler",
}


@dataclass(frozen=True)
class Import:
    module: str  # the importing module
    target: str  # the imported module (a module of ours, or the top-level name of a library)
    names: tuple[str, ...]  # names taken from it (``from target import names``)
    line: int
    local: bool  # inside a function


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _type_checking_only(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            return True
    return False


def _in_function(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    while node in parents:
        node = parents[node]
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            return True
    return False


@cache
def imports() -> tuple[Import, ...]:
    """Every runtime import statement of our modules (``if TYPE_CHECKING:`` blocks left out)."""
    known = modules()
    found = []
    for name, path in known.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(tree):
            if not isinstance(node, (ast.Import, ast.ImportFrom)) or _type_checking_only(node, parents):
                continue
            local = _in_function(node, parents)
            if isinstance(node, ast.Import):
                for alias in node.names:
                    found.append(Import(name, alias.name, (), node.lineno, local))
                continue
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            attrs = []
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in known:  # ``from package import module``: an edge to the module
                    found.append(Import(name, sub, (), node.lineno, local))
                else:
                    attrs.append(alias.name)
            if attrs:
                found.append(Import(name, target, tuple(attrs), node.lineno, local))
    return tuple(found)


def ours(target: str) -> bool:
    return target.split(".")[0] in PACKAGES


def graph() -> dict[str, set[str]]:
    known = modules()
    edges: dict[str, set[str]] = {m: set() for m in known}
    for imp in imports():
        if imp.target in known and imp.target != imp.module:
            edges[imp.module].add(imp.target)
    return edges


def cycles() -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    edges = graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def package_of(module: str) -> str:
    """The layer a module belongs to: ``controller.path.builder`` -> ``controller.path``."""
    if module.startswith("machine_models"):
        return "machine_models"
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else module


def private_imports() -> list[str]:
    return [f"{imp.module}:{imp.line} imports {name} from {imp.target}" for imp in imports()
            if ours(imp.target) and imp.target != imp.module
            for name in imp.names if name.startswith("_") and not name.startswith("__")]


def layer_violations() -> list[str]:
    bad = []
    for imp in imports():
        if not ours(imp.target):
            continue
        src, dst = package_of(imp.module), package_of(imp.target)
        if dst == src or imp.target in SHARED or src not in MAY_IMPORT:
            continue
        if dst not in MAY_IMPORT[src]:
            bad.append(f"{imp.module}:{imp.line} imports {imp.target} ({src} may not import {dst})")
    return bad


def matplotlib_outside_plotting() -> list[str]:
    return [f"{imp.module}:{imp.line}" for imp in imports()
            if imp.target.split(".")[0] == "matplotlib" and imp.module not in PLOTTING]


def test_no_import_cycles():
    assert cycles() == []


def test_no_private_names_across_modules():
    assert private_imports() == []


def test_each_stage_imports_only_the_stages_below_it():
    assert set(MAY_IMPORT) >= {package_of(m) for m in modules() if package_of(m) not in SHARED}
    assert layer_violations() == []


def below(package: str) -> set[str]:
    """Every package ``package`` may load, directly or through the packages it imports."""
    seen: set[str] = set()
    todo = [package]
    while todo:
        for dep in MAY_IMPORT[todo.pop()] - seen:
            seen.add(dep)
            todo.append(dep)
    return seen


@pytest.mark.parametrize("package", sorted(MAY_IMPORT))
def test_importing_a_package_loads_only_what_it_may_import(package):
    code = f"import sys, {package}\nprint('\\n'.join(sorted(sys.modules)))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                            cwd=ROOT).stdout.split()
    ours_loaded = {package_of(m) for m in loaded if ours(m) and m not in SHARED}
    assert ours_loaded <= below(package) | {package}


def test_function_local_imports_only_for_start_up_time():
    local = {(imp.module, imp.target) for imp in imports() if imp.local and not imp.module.startswith("controller.cli")}
    assert local == set(LOCAL_IMPORTS)


def test_matplotlib_only_in_plotting_modules():
    assert matplotlib_outside_plotting() == []
    assert PLOTTING <= set(modules()), "a plotting module listed here does not exist"


def test_every_package_says_what_it_takes_gives_and_must_not_import():
    for name, path in modules().items():
        if path.name != "__init__.py" or name == "controller":
            continue
        doc = " ".join((ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or "").lower().split())
        assert "input" in doc and "output" in doc and "must not import" in doc, f"{path}: docstring"


if __name__ == "__main__":  # pragma: no cover
    for title, rows in (("cycles", cycles()), ("private imports", private_imports()),
                        ("layer violations", layer_violations()), ("matplotlib", matplotlib_outside_plotting())):
        print(f"{title}: {len(rows)}")
        for row in rows:
            print("  ", row)
