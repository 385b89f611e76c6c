"""gcs_tools stands on its own: its modules load nothing of the simulator, and what it shares with the
simulated vehicle (the mission item, the mission file's meaning) has not drifted in the split."""

from __future__ import annotations

import ast
import dataclasses
import json
import pkgutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import gcs_tools
from firmware_sim.gcs import mission as firmware_mission
from gcs_tools.client.mission_file import load_mission, to_mission_items
from gcs_tools.client.mission_item import HOME_ITEM, MissionItem
from tests.support import paths

PACKAGE = Path(gcs_tools.__file__).parent
MISSIONS = sorted(paths.MISSIONS.glob("*.yaml"))
MODULES = sorted(m.name for m in pkgutil.walk_packages(gcs_tools.__path__, "gcs_tools.") if not m.name.endswith("__main__"))
SIMULATOR = ("uvsitl", "firmware_sim")
DEPENDENCIES = ("pymavlink", "zenoh", "foxglove", "mcap", "numpy", "matplotlib", "yaml")
# package of gcs_tools -> what its modules may import of gcs_tools (errors: the error base, a top-level module)
SHARED = {"errors", "log_lines", "yaml_loader"}  # gcs_tools' top-level modules, which every package may import
MAY_IMPORT = {"client": {"client"} | SHARED, "logs": {"logs", "client"} | SHARED,
              "cli": {"cli", "client", "logs"} | SHARED, "simulator": {"simulator", "client", "logs"} | SHARED}

# Runs in a fresh interpreter: import the modules named in argv[1], run uvgcs with the rest of argv if any,
# then report on stderr's last line the exit code and which simulator modules got loaded.
PROBE = """
import importlib, json, sys
code = 0
for name in sys.argv[1].split(","):
    importlib.import_module(name)
if len(sys.argv) > 2:
    from gcs_tools.cli import main
    try:
        code = main(sys.argv[2:])
    except SystemExit as exc:
        code = exc.code
loaded = sorted(m for m in sys.modules if m.partition(".")[0] in %r)
print(json.dumps({"code": code, "simulator": loaded}), file=sys.stderr)
""" % (SIMULATOR,)


@pytest.fixture
def probe(python):
    """Import modules in a fresh interpreter (then run `uvgcs ARGS`): PROBE's report, and the process."""
    def run(modules: list[str], *uvgcs_args: str) -> tuple[dict, subprocess.CompletedProcess]:
        proc = python("-c", PROBE, ",".join(modules), *uvgcs_args, timeout_s=60)
        assert proc.stderr, proc
        return json.loads(proc.stderr.splitlines()[-1]), proc

    return run


def test_the_client_modules_are_all_probed():
    for name in ("client.vehicle", "client.mission_file", "cli.mission", "cli.params", "cli.monitor", "cli.log",
                 "cli.zenoh_echo", "cli", "client.zenoh_keys", "simulator.pytest_plugin", "simulator.launcher",
                 "simulator.demo"):
        assert f"gcs_tools.{name}" in MODULES


@pytest.mark.parametrize("module", MODULES)
def test_importing_a_gcs_module_loads_no_simulator(probe, module):
    report, proc = probe([module])
    assert proc.returncode == 0, proc.stderr
    assert report["simulator"] == []


def fresh(code: str) -> object:
    """What code, run in a fresh interpreter, prints as JSON on the last line of its stdout."""
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


def test_import_gcs_tools_alone_loads_no_dependency_and_no_simulator():
    loaded = fresh("""
        import json, sys
        import gcs_tools
        print(json.dumps(sorted({m.partition(".")[0] for m in sys.modules})))
        """)
    assert "gcs_tools" in loaded
    assert [m for m in loaded if m in DEPENDENCIES + SIMULATOR] == []


def test_the_public_names_load_on_first_use_without_the_simulator():
    report = fresh("""
        import json, sys
        import gcs_tools
        before = [name for name in gcs_tools.__all__ if name in vars(gcs_tools)]
        homes = {name: getattr(getattr(gcs_tools, name), "__module__", None) for name in gcs_tools.__all__}
        from gcs_tools import Vehicle, SitlProcess, load_mission
        print(json.dumps({"before": before, "homes": homes, "dir": dir(gcs_tools),
                          "simulator": sorted(m for m in sys.modules if m.partition(".")[0] in %r)}))
        """ % (SIMULATOR,))
    assert report["before"] == [] and report["simulator"] == []
    assert set(gcs_tools.__all__) <= set(report["dir"])
    assert {"Vehicle", "VehicleError", "CommandRefused", "LinkLost", "load_mission", "SitlProcess"} \
        <= set(report["homes"])
    for name, home in report["homes"].items():  # each a name of gcs_tools' own modules (constants have no __module__)
        assert home is None or home.startswith("gcs_tools."), (name, home)


def test_a_public_name_is_the_object_of_its_module_and_others_are_not_there():
    from gcs_tools.client.vehicle import Vehicle
    from gcs_tools.simulator.launcher import SitlProcess

    assert gcs_tools.Vehicle is Vehicle and gcs_tools.SitlProcess is SitlProcess
    assert issubclass(gcs_tools.CommandRefused, gcs_tools.VehicleError) and issubclass(gcs_tools.VehicleError,
                                                                                        gcs_tools.GcsError)
    with pytest.raises(AttributeError, match="has no attribute 'Vehical'"):
        gcs_tools.Vehical


def gcs_imports(path: Path) -> set[str]:
    """The gcs_tools packages and top-level modules a module imports anywhere in it (TYPE_CHECKING blocks and
    functions too); "gcs_tools" for the package itself, whose public names could be anything."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
        if isinstance(node, ast.ImportFrom) and node.module == "gcs_tools":  # `from gcs_tools import a_module`
            names = [f"gcs_tools.{a.name}" if (PACKAGE / f"{a.name}.py").is_file() else "gcs_tools"
                     for a in node.names]
        found |= {(n.split(".") + ["gcs_tools"])[1] for n in names if n.partition(".")[0] == "gcs_tools"}
    return found


@pytest.mark.parametrize("path", sorted(p for p in PACKAGE.rglob("*.py") if p.parent != PACKAGE),
                         ids=lambda p: str(p.relative_to(PACKAGE)))
def test_the_packages_import_one_way(path):
    package = path.relative_to(PACKAGE).parts[0]
    assert gcs_imports(path) <= MAY_IMPORT[package]


@pytest.mark.parametrize("args, usage, fragment", [
    (["--help"], "usage: uvgcs [-h] COMMAND", "zenoh-echo"),
    (["mission", "--help"], "usage: uvgcs mission [-h]", "--mode {auto,guided}"),
])
def test_uvgcs_help_loads_no_simulator(probe, args, usage, fragment):
    report, proc = probe(["gcs_tools.cli"], *args)
    assert report == {"code": 0, "simulator": []}
    assert proc.stdout.startswith(usage) and fragment in proc.stdout


def test_a_uvgcs_error_is_one_line_exit_2_without_the_simulator(probe):
    report, proc = probe(["gcs_tools.cli"], "dive", "5", "--wait", "-1")
    assert report == {"code": 2, "simulator": []}
    assert proc.stderr.splitlines()[:-1] == ["uvgcs: error: --wait '-1': must be > 0"]


def test_the_pytest_plugin_in_an_unrelated_project_loads_no_simulator(python, tmp_path):
    (tmp_path / "test_other.py").write_text(textwrap.dedent(f"""
        import sys

        def test_nothing_of_the_simulator():
            assert "gcs_tools.simulator.pytest_plugin" in sys.modules  # the entry point did load the plugin
            assert [m for m in sys.modules if m.partition(".")[0] in {SIMULATOR!r}] == []
        """))
    proc = python("-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir", tmp_path, tmp_path, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "1 passed" in proc.stdout


def test_the_two_mission_items_carry_the_same_fields():
    def layout(cls: type) -> list[tuple[str, object, object]]:
        return [(f.name, f.type, f.default) for f in dataclasses.fields(cls)]

    assert layout(MissionItem) == layout(firmware_mission.MissionItem)


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.name)
def test_the_simulated_ardusub_flies_a_shipped_mission_as_the_file_says(path):
    steps = load_mission(path)
    store = firmware_mission.MissionStore(max_depth_m=100.0)
    store.load_items([dataclasses.asdict(item) for item in [HOME_ITEM, *to_mission_items(steps)]])
    executor = store.executor
    executor.start(0.0)
    now_s, depth_m, flown = 0.0, 0.0, []
    while not flown or flown[-1].kind != "done":
        command = executor.update(now_s, depth_m, arrived=True)  # every goal reached at once
        if command is not None:
            flown.append(command)
            depth_m = command.depth_m
        now_s += 0.5
        assert now_s < 1000.0, flown
    expected = [("surface", 0.0, 0.0) if step.depth_m == 0.0 else ("goto", step.depth_m, step.hold_s)
                for step in steps]
    assert [(c.kind, c.depth_m, c.hold_s) for c in flown] == [*expected, ("done", 0.0, 0.0)]
