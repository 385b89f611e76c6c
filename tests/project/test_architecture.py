"""The house as docs/architecture.md draws it: no import circle among the project's files (every import,
TYPE_CHECKING and in-function ones too), the layers' arrows one way, no flat folder of many modules, no
class past 400 lines, no tracker numbers in the code."""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

import pytest

from tests.support.paths import ROOT

PACKAGES = ("firmware_sim", "uvsitl", "gcs_tools")
MAX_MODULES_PER_FOLDER = 14    # "about a dozen": a reader takes in a folder at a glance
MAX_CLASS_LINES = 400


def modules() -> dict[str, Path]:
    """Every module of the three packages by dotted name (a package by its own name)."""
    out = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def imports(path: Path, known: dict[str, Path]) -> set[str]:
    """The project modules a file imports anywhere in it (`from pkg import module` as that module)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name in known}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level and node.module in known:
            for a in node.names:
                full = f"{node.module}.{a.name}"
                found.add(full if full in known else node.module)
    return found


def import_graph() -> dict[str, set[str]]:
    known = modules()
    return {name: imports(path, known) - {name} for name, path in known.items()}


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph.get(child, ())))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return found


def test_no_module_imports_one_that_imports_it_back():
    assert circles(import_graph()) == []


def test_circles_are_found_where_there_are_some():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_layers_import_one_way():
    graph = import_graph()
    for name, deps in graph.items():
        top = {d.partition(".")[0] for d in deps}
        if name.startswith("firmware_sim"):
            assert top <= {"firmware_sim"}, (name, deps)
        elif name.startswith("gcs_tools") and not name.startswith("gcs_tools.simulator"):
            assert top <= {"gcs_tools"}, (name, deps)


@pytest.mark.parametrize("folder", sorted({p.parent for p in modules().values()}), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_folder_is_a_long_flat_list_of_modules(folder):
    count = sum(1 for p in folder.glob("*.py") if p.name not in ("__init__.py", "__main__.py"))
    assert count <= MAX_MODULES_PER_FOLDER, (folder, count)


def test_no_class_is_longer_than_400_lines():
    long = [(path.relative_to(ROOT), node.name, node.end_lineno - node.lineno + 1)
            for path in modules().values() for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
            if isinstance(node, ast.ClassDef) and node.end_lineno - node.lineno + 1 > MAX_CLASS_LINES]
    assert long == []


def test_the_code_cites_no_tracker_numbers():
    pattern = re.compile(r"\b[Ii]ssues? #?\d+\b")
    cited = [f"{path.relative_to(ROOT)}:{n}" for path in [*modules().values(), *ROOT.glob("tests/**/*.py"),
                                                         *ROOT.glob("bench/*.py")]
             for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1) if pattern.search(line)
             and path != Path(__file__).resolve()]
    assert cited == []


def test_every_package_folder_is_one_the_wheel_installs():
    """pyproject.toml lists the packages one by one (config/ installs as uvsitl.defaults), so a new package folder
    left out of it works in the editable checkout and is missing from `pip install .`."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]["packages"])
    folders = {".".join(init.parent.relative_to(ROOT).parts) for top in PACKAGES
               for init in (ROOT / top).rglob("__init__.py")}
    assert folders - listed == set(), "package folders pyproject.toml does not list"
