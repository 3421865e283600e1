"""The layout's rules, checked: the direction of dependencies in planner/ (algorithm packages never
import applications), no import cycle, no private name imported across modules, small modules and
functions, numpydoc docstrings on the public API, and no citation of a file outside the repository."""
from __future__ import annotations

import ast
import os
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
APPLICATIONS = ("io", "plots", "testbed", "campaign", "bench", "cli", "parallel", "dask_backend", "worker_models",
                "api")
"""planner's application packages and modules; everything else in planner/ is the algorithm."""
MAX_MODULE_LINES, MAX_FUNCTION_LINES = 400, 80
LONG_FUNCTIONS = {
    "modelgen/derive.py:build_functions": "the planar derivation, one expression graph; being reworked for growth "
                                          "with the number of joints",
    "modelgen/spatial.py:build_spatial_functions": "the spatial derivation, one expression graph per function set",
    "modelgen/urdf.py:load_spatial_robot": "one pass over a spatial robot file's keys and its URDF",
}
PUBLIC_API = ["planner.api.plan", "planner.api.PlanResult", "planner.api.load_scenario", "planner.api.Scenario",
              "planner.api.load_model", "planner.api.Model", "planner.api.write_result", "planner.refine.refine_path",
              "planner.cli.main.main", "planner.cli.plan.run_plan", "planner.cli.bench.run_bench",
              "planner.cli.simulate.run_simulate"]
NUMPYDOC_CHECKS = {"GL08", "SS01", "PR01", "PR02", "PR04", "RT01", "RT03"}
"""Missing docstring or summary, undocumented, unknown or untyped parameters, missing returns."""


def modules():
    """{dotted module name: path} of planner/ and modelgen/."""
    out = {}
    for root in ("planner", "modelgen"):
        for path in (REPO / root).rglob("*.py"):
            parts = path.relative_to(REPO).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


def imports(name: str, path: Path):
    """(imported module, imported names, at module level?) for every import of a module."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    top = {id(n) for n in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            found.append((target, [a.name for a in node.names], id(node) in top))
        elif isinstance(node, ast.Import):
            found += [(a.name, [], id(node) in top) for a in node.names]
    return found


def resolve(target: str, names, known):
    """The modules an import loads: the target, or target.name where that is a module."""
    out = {target} if target in known else set()
    out |= {f"{target}.{n}" for n in names if f"{target}.{n}" in known}
    return out


def layer(module: str) -> str:
    parts = module.split(".")
    return "application" if parts[0] == "planner" and len(parts) > 1 and parts[1] in APPLICATIONS else "algorithm"


def test_algorithm_never_imports_applications_and_modelgen_never_imports_planner():
    known = modules()
    bad = []
    for name, path in known.items():
        for target, names, _ in imports(name, path):
            for dep in resolve(target, names, known):
                if name.startswith("modelgen") and dep.startswith("planner"):
                    bad.append(f"{name} -> {dep}")
                elif name.startswith("planner") and layer(name) == "algorithm" and dep.startswith("planner") \
                        and layer(dep) == "application":
                    bad.append(f"{name} -> {dep}")
    assert not bad, bad


def test_no_import_cycle():
    """Module-level imports between modules (a package's __init__ re-exporting its modules aside)."""
    known = modules()
    graph = {}
    for name, path in known.items():
        deps = set()
        for target, names, top in imports(name, path):
            if top:
                deps |= {d for d in resolve(target, names, known) if not name.startswith(d + ".")}
        graph[name] = deps - {name}
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        for dep in sorted(graph[node]):
            if state.get(dep) == "open":
                cycles.append(stack[stack.index(dep):] + [dep])
            elif dep not in state:
                visit(dep, stack + [dep])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, cycles


def test_no_private_name_is_imported_across_modules():
    known = modules()
    bad = [f"{name}: {target}.{n}" for name, path in known.items() for target, names, _ in imports(name, path)
           for n in names if n.startswith("_") and not n.startswith("__")]
    assert not bad, bad


def test_every_module_has_a_test_file_named_after_it():
    """planner/x/y.py is tested in tests/planner/x/test_y.py, modelgen/y.py in tests/modelgen/test_y.py
    (``__main__.py`` in ``test_dunder_main.py``); a package's ``__init__.py`` that defines a function or
    class, in the package's ``test_<package>.py``; the file holds at least one test function (an empty or
    placeholder file is no test)."""
    missing, empty = [], []
    for path in sorted([*(REPO / "planner").rglob("*.py"), *(REPO / "modelgen").rglob("*.py")]):
        name = {"__main__": "dunder_main", "__init__": path.parent.name}.get(path.stem, path.stem)
        if path.name == "__init__.py" and not any(isinstance(node, (ast.FunctionDef, ast.ClassDef))
                                                  for node in ast.parse(path.read_text()).body):
            continue                                    # a package that only re-exports
        test = REPO / "tests" / path.parent.relative_to(REPO) / f"test_{name}.py"
        if not test.exists():
            missing.append(f"{path.relative_to(REPO)} -> {test.relative_to(REPO)}")
        elif not any(isinstance(node, ast.FunctionDef) and node.name.startswith("test_")
                     for node in ast.walk(ast.parse(test.read_text()))):
            empty.append(str(test.relative_to(REPO)))
    assert not missing, "modules without their test file:\n" + "\n".join(missing)
    assert not empty, "test files without a test function:\n" + "\n".join(empty)


def test_modules_and_functions_are_small():
    big_modules, long_functions = [], []
    for name, path in modules().items():
        text = path.read_text()
        if len(text.splitlines()) > MAX_MODULE_LINES:
            big_modules.append(f"{path.relative_to(REPO)}: {len(text.splitlines())} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                key = f"{path.relative_to(REPO).as_posix()}:{node.name}"
                if node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES and key not in LONG_FUNCTIONS:
                    long_functions.append(f"{key}: {node.end_lineno - node.lineno + 1} lines")
    assert not big_modules, big_modules
    assert not long_functions, long_functions


@pytest.mark.parametrize("name", PUBLIC_API)
def test_public_api_docstrings_follow_numpydoc(name):
    validate = pytest.importorskip("numpydoc.validate", reason="numpydoc is a test dependency").validate
    errors = [(code, text) for code, text in validate(name)["errors"] if code in NUMPYDOC_CHECKS]
    assert not errors, errors


def tracked_text_files():
    """The repository's text files, without walking into hidden folders, build/ or __pycache__
    (the virtual environment alone holds tens of thousands of files)."""
    found = []
    for folder, dirs, files in os.walk(REPO):
        dirs[:] = [d for d in dirs if not d.startswith(".") and d not in ("build", "__pycache__")]
        found += [Path(folder) / f for f in files
                  if not f.startswith(".") and Path(f).suffix in (".py", ".md", ".toml", ".c", ".h", ".txt")]
    return found


def test_nothing_cites_a_file_outside_the_repository():
    bad = []
    for path in tracked_text_files():
        text = path.read_text(errors="replace")
        for pattern in ("DESIGN.md", "../shared", "/work/shared"):
            if pattern in text and path != Path(__file__):
                bad.append(f"{path.relative_to(REPO)}: {pattern}")
    assert not bad, bad


def test_every_cited_document_exists():
    bad = []
    for path in tracked_text_files():
        for cited in re.findall(r"\bdocs/[\w./-]+\.md\b", path.read_text(errors="replace")):
            if not (REPO / cited).is_file():
                bad.append(f"{path.relative_to(REPO)}: {cited}")
    assert not bad, bad


def test_committed_results_record_no_machine_paths():
    """docs/results must reproduce from a clone: commands and inputs relative to the repository."""
    bad = []
    for path in (REPO / "docs" / "results").rglob("*"):
        if path.suffix in (".md", ".json", ".csv"):
            for pattern in ("/work/", "/tmp/", "/home/", "/root/"):
                if pattern in path.read_text(errors="replace"):
                    bad.append(f"{path.relative_to(REPO)}: {pattern}")
    assert not bad, bad
