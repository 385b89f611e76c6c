"""The examples in gcs_tools' docstrings call it as it is: every call of a gcs_tools function or method in
a Python example binds to the real signature, and the mission file example is a valid mission."""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import textwrap

import gcs_tools
from gcs_tools.client import mission_file

# every module of the package and of its subpackages (not __main__, which runs the CLI when imported)
MODULES = sorted(m.name for m in pkgutil.walk_packages(gcs_tools.__path__, "gcs_tools.")
                 if not m.name.endswith("__main__"))


def _gcs_objects() -> list[tuple[str, object]]:
    """(qualified name, object) of every gcs_tools module and the classes, functions and methods it defines."""
    found: list[tuple[str, object]] = []
    for name in MODULES:
        module = importlib.import_module(name)
        found.append((name, module))
        for attr, obj in vars(module).items():
            if getattr(obj, "__module__", None) != name:
                continue
            found.append((f"{name}.{attr}", obj))
            if inspect.isclass(obj):
                found += [(f"{name}.{attr}.{m}", fn) for m, fn in vars(obj).items() if inspect.isfunction(fn)]
    return found


def _indented(doc: str) -> list[str]:
    """The indented blocks of a docstring (its examples), dedented."""
    blocks, block = [], []
    for line in [*inspect.cleandoc(doc).splitlines(), "end"]:
        if line.startswith("    ") or (block and not line.strip()):
            block.append(line)
        elif block:
            blocks.append(textwrap.dedent("\n".join(block)))
            block = []
    return blocks


def _code_blocks(doc: str) -> list[ast.Module]:
    """The examples of a docstring that parse as Python (the YAML and marker snippets do not)."""
    trees = []
    for block in _indented(doc):
        try:
            trees.append(ast.parse(block))
        except SyntaxError:
            pass
    return trees


def _fits(fn, call: ast.Call) -> bool:
    """Whether call's arguments bind to fn's signature (self supplied when it is a method called on an object)."""
    method = isinstance(call.func, ast.Attribute) and "." in fn.__qualname__
    try:
        inspect.signature(fn).bind(*[None] * (method + len(call.args)),
                                   **{k.arg: None for k in call.keywords if k.arg is not None})
    except TypeError:
        return False
    return True


def test_docstring_examples_call_gcs_tools_as_it_is():
    objects = _gcs_objects()
    callables: dict[str, list] = {}
    for _, obj in objects:
        if inspect.isfunction(obj) and not obj.__name__.startswith("_"):
            callables.setdefault(obj.__name__, []).append(obj)
    checked = []
    for where, obj in objects:
        for tree in _code_blocks(inspect.getdoc(obj) or ""):
            for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call)):
                name = getattr(call.func, "attr", getattr(call.func, "id", None))
                if name not in callables or any(isinstance(a, ast.Starred) for a in call.args):
                    continue
                assert any(_fits(fn, call) for fn in callables[name]), \
                    f"{where}: {ast.unparse(call)} fits no signature of {name}: " \
                    + "; ".join(str(inspect.signature(fn)) for fn in callables[name])
                checked.append(name)
    assert {"arm", "set_mode", "goto_depth", "wait_arrival"} <= set(checked)


def test_the_mission_file_docstring_example_is_a_valid_mission():
    example = _indented(mission_file.__doc__)[0]
    assert [(s.depth_m, s.hold_s, s.tolerance_m, s.surface, s.release)
            for s in mission_file.parse_mission(example)] == \
        [(5.0, 10.0, 0.1, False, False), (0.0, 0.0, 0.1, True, False), (5.0, 0.0, 0.1, False, True)]
