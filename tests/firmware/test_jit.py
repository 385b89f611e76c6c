"""The compiled numerical core against its own source run as plain Python (NUMBA_DISABLE_JIT=1), and its import cost."""

import collections
import json
import re
import time

import numpy as np
import pytest

pytestmark = pytest.mark.long

SCRIPT = """
import json, sys
import numpy as np
from firmware_sim.control.planner import plan
from uvsitl.config import load_config
from uvsitl.offline.montecarlo import draw_plants, fly, plant_of_run
from uvsitl.offline.simulate import simulate
config = load_config()
vehicle, ctrl, thrust, power = config.vehicle(), config.controller(), config.thrust(), config.power()
traj = plan(0.0, 0.0, 2.0, vehicle, thrust, config.planner())
plants = draw_plants(3, 9, vehicle, 0.75, 5.0)
dive = simulate(traj, vehicle, ctrl, thrust, power, plant_of_run(plants, 4), 0.002, 3.0)
batch = fly(traj, vehicle, ctrl, thrust, power, plants, 0.002, 3.0, 0.02)
json.dump({"dive": [getattr(dive, n).tolist() for n in ("z", "v", "a", "z_d", "thrust", "s", "energy_j")],
           "batch": [batch.arrival_time_s.tolist(), batch.peak_depth_error_m.tolist(), batch.peak_thrust_n.tolist(),
                     batch.energy_j.tolist(), batch.saturated.tolist()]}, sys.stdout)
"""


@pytest.fixture
def run_python(python):
    """`python -c CODE` with the environment variables env, which must exit 0."""
    def run(code: str, **env: str):
        out = python("-c", code, timeout_s=600, env=env)
        assert out.returncode == 0, out.stderr
        return out

    return run


def test_compiled_dive_and_batch_equal_the_plain_python_reference(run_python):
    compiled = json.loads(run_python(SCRIPT).stdout)
    reference = json.loads(run_python(SCRIPT, NUMBA_DISABLE_JIT="1").stdout)
    for part in ("dive", "batch"):
        for got, want in zip(compiled[part], reference[part], strict=True):
            assert np.allclose(np.asarray(got, dtype=float), np.asarray(want, dtype=float), rtol=1e-12, atol=1e-12,
                               equal_nan=True), part
    assert len(compiled["dive"][0]) == 1501


SITL_SCRIPT = """
import json, sys
from pymavlink.dialects.v20 import ardupilotmega as mavlink2
from uvsitl.config import load_config
from uvsitl.sitl.vehicle import Sitl, SitlOptions
config = load_config()
sitl = Sitl(config, SitlOptions(1, None, ("127.0.0.1", 0), (), duration_s=30.0))  # the shipped defaults
gcs, decoder = mavlink2.MAVLink(None, 255, 190), mavlink2.MAVLink(None, 1, 1)
mask = 0b0000_1101_1111_1000  # the position (its home lat/lon) used, as ArduSub flies a GUIDED target
lat, lon = (round(v * 1e7) for v in config["position"]["home"][:2])
for msg in (mavlink2.MAVLink_command_long_message(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0),
            mavlink2.MAVLink_command_long_message(1, 1, mavlink2.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0),
            mavlink2.MAVLink_set_position_target_global_int_message(0, 1, 1, 6, mask, lat, lon, -8.0, 0, 0, 0, 0, 0, 0,
                                                                    0, 0)):
    sitl.autopilot.handle_message(decoder.decode(bytearray(msg.pack(gcs))), 0, 0.0)
ticks = []
real_absorb = sitl.autopilot.absorb_span
sitl.autopilot.absorb_span = lambda window, *rest: ticks.append(window.state[0]) or real_absorb(window, *rest)
assert sitl.run() == 0
ap = sitl.autopilot
json.dump([len(ticks), sitl.z_m, sitl.v_mps, sitl.thrust_n, ap.state.s_mps, ap.battery.energy_j,
           *sitl.plant_state.tolist()], sys.stdout)
"""


def test_the_sitls_compiled_spans_equal_their_plain_python_reference(run_python):
    """A 30 s GUIDED dive to 8 m through the SITL loop, its spans compiled and as plain Python."""
    compiled = json.loads(run_python(SITL_SCRIPT).stdout)
    reference = json.loads(run_python(SITL_SCRIPT, NUMBA_DISABLE_JIT="1").stdout)
    assert compiled[0] >= 10 and compiled[1] > 7.9  # spans of up to QUIET_MAX_TICKS ticks flew most of it
    assert np.allclose(compiled, reference, rtol=1e-12, atol=1e-12)


def test_plan_and_help_do_not_import_numba(run_python):
    code = """
import contextlib, io, sys
from uvsitl.cli import main
for argv in (["plan", "--target", "12", "--json"], ["--help"]):
    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
        main(argv)
    assert "numba" not in sys.modules, argv
print("ok")
"""
    assert run_python(code).stdout.strip() == "ok"


def test_the_first_compile_is_announced_once_for_the_whole_warm_up_then_cached(run_python, tmp_path):
    """A paced SITL on an empty cache compiles its loop's kernels in its warm-up: one line as it begins, one with
    the time when all are done; run again it loads them from the cache and says nothing."""
    code = ("import sys; from uvsitl.cli import main; sys.exit(main(['run', '--mavlink-listen', 'udp:127.0.0.1:0', "
            "'--mavlink-out', 'none', '--no-zenoh', '--speedup', '20', '--duration', '0.5']))")
    began_s = time.monotonic()
    first = run_python(code, NUMBA_CACHE_DIR=str(tmp_path)).stderr.splitlines()
    first_s = time.monotonic() - began_s
    second = run_python(code, NUMBA_CACHE_DIR=str(tmp_path)).stderr
    second_s = time.monotonic() - began_s - first_s
    assert first.count("compiling the numerical core (first run only)...") == 1, first
    said_s = [float(m[1]) for line in first if (m := re.fullmatch(r"compiled the numerical core in (\d+\.\d) s", line))]
    assert len(said_s) == 1, first
    assert said_s[0] > 0.5 * (first_s - second_s), (said_s, first_s, second_s)  # all of it, not one kernel
    assert "compil" not in second, second
    assert any(tmp_path.rglob("*.nbi"))  # numba's cache index, under the given directory


TWICE_PROBE = """
import sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import twice
print(twice.twice(eval(sys.argv[2])))
"""


def test_a_kernels_first_compile_for_new_argument_types_is_announced(python, tmp_path):
    """A kernel the cache holds for one signature, called in a later process with other argument types (a vehicle
    of the other depth controller), compiles and says so; called again with either, it loads and says nothing."""
    from firmware_sim.jit import ANNOUNCE

    (tmp_path / "twice.py").write_text("from firmware_sim.jit import kernel\n\n\n@kernel\n"
                                       "def twice(x):\n    return 2.0 * x\n")
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def said(argument: str) -> list[str]:
        out = python("-c", TWICE_PROBE, tmp_path, argument, timeout_s=300, env=env)
        assert out.returncode == 0, out.stderr
        return out.stderr.splitlines()

    assert ANNOUNCE in said("1.5")
    assert ANNOUNCE not in said("1.5")
    assert ANNOUNCE in said("np.ones(2)")
    assert ANNOUNCE not in said("np.ones(2)") + said("1.5")


SPANS_PROBE = """
import json
from numba.core import event
from uvsitl.config import load_config
from uvsitl.sitl.warm_up import warm_up
from uvsitl.world.build import plant_from_config, sensors_from_config
compiled = event.RecordingListener()
event.register("numba:compile", compiled)
config = load_config()
sensor = sensors_from_config(config, config["sitl"]["autopilot_hz"])[0].model
warm_up(config.firmware(1), sensor, plant_from_config(config, ideal_thrusters=config["thrusters"]["ideal"]), spans=True)
print(json.dumps(sorted({f"{e.data['dispatcher'].py_func.__module__}.{e.data['dispatcher'].py_func.__qualname__}"
                         for _, e in compiled.buffer if e.is_start})))
"""


def test_an_smc_vehicles_spans_compile_none_of_ardusubs_controller(run_python, tmp_path):
    """On an empty cache, the warm-up of a vehicle the SMC flies, compiled spans and all, compiles the span's
    kernels and the SMC's, and none of ArduSub's depth controller, which its spans carry but never run."""
    compiled = json.loads(run_python(SPANS_PROBE, NUMBA_CACHE_DIR=str(tmp_path)).stdout)
    assert {"uvsitl.sitl.fast_loop.fly_quiet", "firmware_sim.flight.fast_tick.fast_tick",
            "firmware_sim.control.smc.smc_law"} <= set(compiled), compiled
    ardusubs = [name for name in compiled if name.startswith("firmware_sim.control.ardusub_psc.")
                or name == "firmware_sim.flight.fast_tick._psc_step"]
    assert not ardusubs, ardusubs


LOCK_PROBE = """
import fcntl, pathlib, sys, threading
sys.path.insert(0, sys.argv[1])
import lockprobe
from firmware_sim import jit
cache = pathlib.Path(lockprobe.twice.dispatcher()._cache.cache_path)
cache.mkdir(parents=True, exist_ok=True)
with open(cache / jit.INDEX_LOCK, "a") as held:
    fcntl.flock(held, fcntl.LOCK_EX)
    compiling = threading.Thread(target=lockprobe.twice, args=(1.5,))
    compiling.start()
    compiling.join(5.0)
    waited = compiling.is_alive() and not list(cache.glob("*.nbi"))
    fcntl.flock(held, fcntl.LOCK_UN)
compiling.join()
print(waited, len(list(cache.glob("*.nbi"))))
"""


def test_a_kernels_cache_index_is_saved_under_its_lock(python, tmp_path):
    """While another process holds a kernel cache directory's lock, a compile there waits to save its index (a
    tiny kernel's compile takes a second or two; five are given), and saves it once the lock is let go: two
    processes compiling at once cannot interleave their read-change-write of numba's index."""
    pytest.importorskip("fcntl")
    (tmp_path / "lockprobe.py").write_text("from firmware_sim.jit import kernel\n\n\n@kernel\n"
                                           "def twice(x: float) -> float:\n    return 2.0 * x\n")
    out = python("-c", LOCK_PROBE, tmp_path, timeout_s=300, env={"NUMBA_CACHE_DIR": str(tmp_path / "cache")})
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "1"]


RUNTIME_PROBE = """
import sys
sys.path.insert(0, sys.argv[1])
if sys.argv[2] == "cached":  # the runtime's functions must come from the cache: compiling them fails
    from numba.core.runtime import nrtdynmod
    nrtdynmod.create_nrt_module = None
import ramp
print(ramp.ramp(5).tolist())
"""


def test_numbas_runtime_is_compiled_once_then_loaded_from_the_cache(python, tmp_path):
    """A kernel that allocates (its arrays counted by numba's runtime) runs on an empty cache, which keeps the
    runtime's compiled functions; the next process loads them and compiles none; a cache file that is not
    numba's (cut short, a bit flipped in the code) is compiled again and replaced."""
    (tmp_path / "ramp.py").write_text("import numpy as np\nfrom firmware_sim.jit import kernel\n\n\n@kernel\n"
                                      "def ramp(n: int) -> np.ndarray:\n    out = np.empty(n)\n"
                                      "    for i in range(n):\n        out[i] = 2.0 * i\n    return out\n")
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def ramp(how: str) -> list[float]:
        out = python("-c", RUNTIME_PROBE, tmp_path, how, timeout_s=300, env=env)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    assert ramp("compiled") == [0.0, 2.0, 4.0, 6.0, 8.0]
    saved = list((tmp_path / "cache").rglob("numba-runtime-*.pickle"))
    assert len(saved) == 1
    assert ramp("cached") == [0.0, 2.0, 4.0, 6.0, 8.0]
    whole = saved[0].read_bytes()
    for damaged in (b"not a pickle", whole[:-100], whole[:40] + bytes([whole[40] ^ 1]) + whole[41:]):
        saved[0].write_bytes(damaged)
        assert ramp("compiled") == [0.0, 2.0, 4.0, 6.0, 8.0]
        assert ramp("cached") == [0.0, 2.0, 4.0, 6.0, 8.0]  # the damaged file was replaced
    assert list((tmp_path / "cache").rglob("numba-runtime-*")) == saved  # no part-written file left


def test_a_warm_simulate_loads_no_more_than_its_kernel_needs(run_python):
    """`uvsitl simulate` on a warm cache (a process before it filled it): its kernel loaded without numba's array
    constructors (the dive's arrays come from its caller), numpy.ma (numba's check of an argument for a masked
    array) or scipy (numba's check of its version at import); scipy still imports afterwards."""
    code = """
import contextlib, io, json, sys
from uvsitl.cli import main
with contextlib.redirect_stdout(io.StringIO()) as out:
    assert main(["simulate", "--target", "12", "--json"]) == 0
print(json.dumps([json.loads(out.getvalue())["final_depth_m"],
                  [m for m in ("numba", "numba.np.arrayobj", "numpy.ma", "scipy") if m in sys.modules]]))
import scipy.linalg
"""
    run_python(code)  # fills the cache, if it was not
    depth, loaded = json.loads(run_python(code).stdout)
    assert abs(depth - 12.0) < 0.01
    assert loaded == ["numba"]


def read_only(array: np.ndarray) -> np.ndarray:
    """A read-only view of array (its layout kept)."""
    view = array.view()
    view.flags.writeable = False
    return view


@pytest.mark.parametrize("value", [
    np.zeros(3), np.zeros((2, 3)), np.zeros((2, 3), order="F"), np.zeros((4, 4))[::2, ::2], np.arange(3),
    np.zeros(2, dtype=np.float32), np.array(1.5), (1.0, np.zeros(2)), (np.zeros(2), (np.zeros((1, 1)), 3)),
    (1.0, 2.0, 3.0, read_only(np.zeros(4)), read_only(np.zeros(4))), 2.5, 7, True, np.float64(2.5)])
def test_a_kernels_argument_types_are_numbas(value):
    """jit's typing of a kernel's arguments (plain arrays, tuples of them, as the power table is) gives
    numba.typeof's types, read-only arrays of every layout and NamedTuples too."""
    numba = pytest.importorskip("numba")
    from firmware_sim import jit

    assert jit._arg_type(value) == numba.typeof(value)
    if isinstance(value, np.ndarray):
        assert jit._arg_type(read_only(value)) == numba.typeof(read_only(value))
    pair = collections.namedtuple("Pair", "first second")(value, np.zeros(2))
    assert jit._arg_type(pair) == numba.typeof(pair)
