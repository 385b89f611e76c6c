"""What a command loads before it does its work: its own subcommand's module only, no compiler where none runs,
and after `uvsitl warm` nothing left to compile."""

import importlib
import json
from collections.abc import Callable

import pytest

from gcs_tools.cli import COMMANDS as UVGCS_COMMANDS
from tests.support import warm_cache
from tests.support.ardupilot_rig import physics
from uvsitl.cli import COMMANDS as UVSITL_COMMANDS

pytestmark = pytest.mark.long

LOOPBACK = ["--mavlink-listen", "udp:127.0.0.1:0", "--mavlink-out", "none", "--no-zenoh"]
COMPILE_WORDS = ("compiling the numerical core", "compiled the numerical core")

# Runs a command line in a fresh interpreter and prints, as its last line, which of the named modules it loaded.
PROBE = """
import contextlib, io, json, sys
from {package} import main
argv, watched = json.loads(sys.argv[1]), json.loads(sys.argv[2])
with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
    code = main(argv)
print(json.dumps(sorted(m for m in sys.modules if m in watched)))
"""


def loaded(python: Callable, package: str, argv: list[str], watched: list[str]) -> set[str]:
    """The modules of watched that `package`'s main(argv), run in a fresh interpreter, imported (a package is there
    once any of it is)."""
    out = python("-c", PROBE.format(package=package), json.dumps(argv), json.dumps(watched), timeout_s=300)
    assert out.returncode == 0, out.stderr
    return set(json.loads(out.stdout.splitlines()[-1]))


@pytest.mark.parametrize(("prog", "commands"), [("uvsitl.cli", UVSITL_COMMANDS), ("gcs_tools.cli", UVGCS_COMMANDS)])
def test_help_lists_every_command_with_its_modules_first_docstring_line(python, prog, commands):
    out = python("-m", prog, "--help")
    assert out.returncode == 0, out.stderr
    words = " ".join(out.stdout.split())  # argparse wraps the helps at the terminal's width
    for name, module in commands.items():
        assert f" {name} {' '.join(importlib.import_module(module).__doc__.splitlines()[0].split())} " in words + " "


@pytest.mark.parametrize(("package", "commands"), [("uvsitl.cli", UVSITL_COMMANDS), ("gcs_tools.cli", UVGCS_COMMANDS)])
def test_help_imports_no_subcommand_numpy_or_pymavlink(python, package, commands):
    assert loaded(python, package, ["--help"], [*commands.values(), "numpy", "pymavlink", "zenoh", "numba"]) == set()


def test_plan_and_presets_import_their_own_module_only_and_no_compiler_or_mavlink(python):
    """A plan reads the configuration (its parameter table among it) but speaks no MAVLink: pymavlink's dialect
    alone is about a third of such a start."""
    others = [m for name, m in UVSITL_COMMANDS.items() if name not in ("plan", "presets")]
    heavy = ["numba", "llvmlite", "scipy", "zenoh", "foxglove", "matplotlib", "pymavlink"]
    assert loaded(python, "uvsitl.cli", ["plan", "--target", "12"], [*others, *heavy, "uvsitl.cli.presets"]) == set()
    assert loaded(python, "uvsitl.cli", ["presets"], [*others, *heavy, "uvsitl.cli.plan"]) == set()


# The collector's state after a command: on or off, and whether anything was frozen out of its scans.
COLLECTOR_PROBE = """
import contextlib, gc, io, json, sys
from uvsitl.cli import main
sys.argv = ["uvsitl", *json.loads(sys.argv[1])]
with contextlib.redirect_stdout(io.StringIO()):
    main({argv})
print(json.dumps([gc.isenabled(), gc.get_freeze_count() > 0]))
"""


@pytest.mark.parametrize(("argv", "frozen"), [("", True), ("sys.argv[1:]", False)])
def test_a_command_keeps_the_collector_on_freezing_only_a_process_of_its_own(python, argv, frozen):
    """Run as the process's command (no argv), the start's and the command's objects leave the collector's
    scans and the collector is on again after the imports; a caller's own collector (argv given) is left alone."""
    out = python("-c", COLLECTOR_PROBE.format(argv=argv), json.dumps(["plan", "--target", "12", "--json"]))
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.splitlines()[-1]) == [True, frozen]


def test_a_paced_sitl_runs_its_kernels_as_python_without_the_compiler(python):
    run = ["run", *LOOPBACK, "--speedup", "1", "--duration", "0.2"]
    assert loaded(python, "uvsitl.cli", run, ["numba", "llvmlite", "scipy", "zenoh", "foxglove", "matplotlib"]) == set()


def test_a_paced_fleet_flies_its_kernels_compiled(python):
    """A fleet's vehicles at speedup 1 stay compiled (its spans as plain Python would cost a hundred vehicles about
    twice the CPU a tick): the fleet process loads numba, which a plain-Python run never imports."""
    fleet = ["fleet", "--count", "2", "--speedup", "1", "--no-zenoh", "--duration", "0.2"]
    assert loaded(python, "uvsitl.cli", fleet, ["numba"]) == {"numba"}


def test_a_compiled_sitl_start_loads_neither_scipy_linalg_nor_mavutil(python):
    """numba's check for scipy's BLAS is kept out of the start (firmware_sim.jit), as is the ground station's
    pymavlink.mavutil; scipy.linalg stays importable after. A kernel loaded from the cache loads none of numba's
    library of implementations (numba.np.arraymath and the rest), which only a compile uses."""
    run = ["run", *LOOPBACK, "--speedup", "max", "--duration", "0.1"]
    got = loaded(python, "uvsitl.cli", run, ["numba", "scipy.linalg", "pymavlink.mavutil", "ssl"])
    assert got == {"numba"}
    code = ("import uvsitl.world.plant as plant, sys; "
            "plant.integrate(0.0, 0.0, 0.0, 0.0, 0.001, 1, plant.PlantParams().row, plant.PlantParams().start_state());"
            "loaded = 'numba.np.arraymath' in sys.modules; import scipy.linalg; "
            "print(scipy.linalg.cython_blas.__name__, loaded)")
    outs = [python("-c", code, timeout_s=300) for _ in range(2)]  # the first may compile, the second loads
    assert all(out.returncode == 0 for out in outs), [out.stderr for out in outs]
    assert outs[0].stdout.split()[0] == "scipy.linalg.cython_blas"
    assert outs[1].stdout.split() == ["scipy.linalg.cython_blas", "False"]


def test_warm_compiles_every_commands_kernels_once_then_nothing_compiles(uvsitl, tmp_path):
    """On an empty cache of its own, or the session's when the session began on an empty one and warmed it
    (tests/support/warm_cache.py: what that warm printed is read back)."""
    session_warm = warm_cache.recorded()
    cache = {} if session_warm else {"NUMBA_CACHE_DIR": str(tmp_path)}

    def in_cache(*argv: str):
        out = uvsitl(*argv, timeout_s=900, env=cache)
        assert out.returncode == 0, out.stderr
        return out

    first = session_warm or in_cache("warm")
    assert first.returncode == 0, first.stderr
    steps = [line for line in first.stdout.splitlines() if line.startswith("uvsitl warm: uvsitl ")]
    assert len(steps) == 6, first.stdout  # one line as each command's kernels are in the cache
    assert first.stdout.splitlines()[-1].startswith("uvsitl warm: done in ")
    assert COMPILE_WORDS[0] in first.stderr
    for argv in (["warm"], ["run", *LOOPBACK, "--speedup", "max", "--duration", "0.5"],
                 ["run", *LOOPBACK, "--speedup", "20", "--duration", "0.2"],
                 ["run", *LOOPBACK, "--speedup", "max", "--duration", "0.2", "--set", "controller.kind=ardusub"],
                 ["simulate", "--target", "3", "--json"],
                 ["montecarlo", "--target", "3", "--runs", "20", "--json"]):
        again = in_cache(*argv)
        assert not any(word in again.stderr for word in COMPILE_WORDS), (argv, again.stderr)
    with physics(env=cache) as (_, output):
        pass
    assert not any(word in output.text() for word in COMPILE_WORDS), output.text()
