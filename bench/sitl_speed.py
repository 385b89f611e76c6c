"""SITL speed: the real-time factor `uvsitl run --speedup max` holds at the default rates (physics
1000 Hz, autopilot 400 Hz), armed in GUIDED, diving 12 m then holding, against BASELINE (c382572, the commit
before the compiled core, checked out by bench.baseline) and against this checkout's own source run as plain
Python (NUMBA_DISABLE_JIT=1), all in the same run, rounds interleaved, best of each.

idle: the loop in-process with no link at all (what `--mavlink-out none --no-zenoh` and no station give),
the vehicle armed and sent its goal at t = 0 through Autopilot.handle_message; IDLE_S simulated seconds
(PLAIN_IDLE_S as plain Python). The real-time factor is the run's own (Sitl.figures), the CPU time the
process's over the loop. Targets: >= 1000x and >= 10x BASELINE's.

streams: a real `uvsitl run` child on loopback with ArduSub's default streams going to a pymavlink ground
station that decodes every message (bench.sitl_support.Station, in this process), STREAMS_S simulated
seconds, each side's child the same command line. The station's heartbeats come every 0.1 s of wall time,
tens of simulated seconds at these speeds, so the GCS failsafe is off (FS_GCS_ENABLE 0) and the share of
armed HEARTBEATs shows the vehicle flew throughout. The station's decoding shares the two cores: its CPU
share (this process's CPU time over the run's wall time) is reported beside the figure. Target >= 3x.

Where the time goes, before and after. Before: BASELINE's own bench (its sitl_speed._parts_us: the CPU of
each part of a per-tick tick, measured on the same work). After: the idle run in-process with each piece
timed (process CPU): the compiled spans, their set-up and take-back (quiet_window, absorb_span, the
reading a fault would hold), the ticks Autopilot.tick still runs (a task or stream due, an SMC warning),
and the rest of the loop, each over all the ticks flown.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from bench.baseline import REPO, checkout, python_of, run_python
from bench.common import Figure, Result, print_figures, seconds_per_call
from bench.firmware_tick import AUTOPILOT_HZ, diving_autopilot, us_per_tick
from bench.sitl_support import Station, sitl, summary_of
from firmware_sim.gcs.telemetry import BUILDERS
from uvsitl.world.faults import FaultInjector
from uvsitl.links.mavlink_udp import MavlinkUdp
from uvsitl.world.plant import PlantParams, integrate
from uvsitl.world.sensors import DepthSensor, DepthSensorModel

BASELINE = "c382572"
ROUNDS = 2
IDLE_S = 3000.0
PLAIN_IDLE_S = 60.0
STREAMS_S = 300.0
IDLE_TARGET_RTF, IDLE_TARGET_RATIO, STREAMS_TARGET_RATIO = 1000.0, 10.0, 3.0
ARM_AND_DIVE = """
from pymavlink.dialects.v20 import ardupilotmega as mavlink2
from uvsitl.config import load_config
from uvsitl.sitl.vehicle import Sitl, SitlOptions
config = load_config()
sitl = Sitl(config, SitlOptions(1, None, ("127.0.0.1", 0), (), duration_s={duration}))
gcs, decoder = mavlink2.MAVLink(None, 255, 190), mavlink2.MAVLink(None, 1, 1)
lat, lon = (round(v * 1e7) for v in config["position"]["home"][:2])   # a GUIDED target where the vehicle is
for msg in (mavlink2.MAVLink_command_long_message(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0),
            mavlink2.MAVLink_command_long_message(1, 1, mavlink2.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0),
            mavlink2.MAVLink_set_position_target_global_int_message(
                0, 1, 1, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b0000_1101_1111_1000, lat, lon, -12.0, 0, 0, 0,
                0, 0, 0, 0, 0)):
    sitl.autopilot.handle_message(decoder.decode(bytearray(msg.pack(gcs))), 0, 0.0)
"""
IDLE = ARM_AND_DIVE + """
import json, time
began = time.process_time()
assert sitl.run() == 0
cpu_s = time.process_time() - began
print(json.dumps({{"rtf": sitl.figures()["real_time_factor"], "cpu_s": cpu_s, "simulated_s": sitl.now_us / 1e6,
                  "depth_m": sitl.z_m, "armed": sitl.autopilot.state.armed}}))
"""
PROFILE = ARM_AND_DIVE + """
import json, time
from uvsitl.sitl import fast_loop
spent = {{"compiled_spans": 0.0, "span_setup_and_take_back": 0.0, "python_ticks": 0.0}}
calls = {{"spans": 0, "python_ticks": 0}}
def timed(fn, part, count=None):
    def wrapped(*args):
        began = time.process_time()
        out = fn(*args)
        spent[part] += time.process_time() - began
        if count:
            calls[count] += 1
        return out
    return wrapped
fast_loop.fly_quiet = timed(fast_loop.fly_quiet, "compiled_spans", "spans")
sitl.spans.fly = timed(sitl.spans.fly, "span_setup_and_take_back")
sitl.autopilot.tick = timed(sitl.autopilot.tick, "python_ticks", "python_ticks")
began = time.process_time()
assert sitl.run() == 0
total = time.process_time() - began
spent["span_setup_and_take_back"] -= spent["compiled_spans"]
spent["loop_and_rest"] = total - sum(spent.values())
ticks = sitl.now_us / 1e6 * 400
print(json.dumps({{"us_per_tick": {{k: v / ticks * 1e6 for k, v in spent.items()}}, "calls": calls,
                  "ticks": ticks}}))
"""
PARTS = """
import json
from bench.sitl_speed import _parts_us
print(json.dumps(_parts_us({messages_per_tick}, {simulated_s})))
"""


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _own_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


@contextmanager
def _in(tree: Path) -> Iterator[None]:
    """Run with tree as the working directory: `python -m uvsitl.cli` there imports that checkout's uvsitl."""
    here = os.getcwd()
    os.chdir(tree)
    try:
        yield
    finally:
        os.chdir(here)


def _fly(simulated_s: float, tree: Path = REPO, python: str = sys.executable) -> dict:
    """A streams run of the checkout at tree: its summary, the messages the station got by type, the share of
    them armed HEARTBEATs, the SITL's CPU time (s), and this process's (the station's) CPU share of the run."""
    cpu, own, began = _children_cpu_s(), _own_cpu_s(), time.perf_counter()
    proc = sitl("max", simulated_s, settings=("failsafe.gcs_enable=0",))
    proc.argv[0] = python
    with _in(tree), proc:
        station = Station(proc.mavlink_url)
        try:
            if simulated_s > 0.0:
                station.arm_guided()
                station.dive_to(12.0)
            deadline = time.monotonic() + 600.0
            while proc._proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            settled = -1
            while sum(station.counts.values()) != settled:  # the station decodes what is still queued for it
                settled = sum(station.counts.values())
                time.sleep(0.3)
        finally:
            station.close()
    wall = time.perf_counter() - began
    armed = station.armed_heartbeats / max(1, station.counts.get("HEARTBEAT", 0))
    return {"summary": summary_of(proc.figures), "messages": dict(station.counts), "armed_share": armed,
            "sitl_cpu_s": _children_cpu_s() - cpu, "station_cpu_share": (_own_cpu_s() - own) / wall}


def _parts_us(messages_per_tick: float, simulated_s: float) -> dict[str, float]:
    """CPU microseconds each part of a per-tick tick costs, measured in this process on the same work (the 12 m
    dive, then holding, in the run's proportions): what a tick costs when it runs through Autopilot.tick."""
    ap, readings = diving_autopilot()
    dive_s = ap.active_plan.t_end
    moving = int(dive_s * AUTOPILOT_HZ)
    firmware = (us_per_tick(slice(0, moving)) * dive_s + us_per_tick(slice(moving, len(readings))) *
                (simulated_s - dive_s)) / simulated_s
    plant = PlantParams.nominal(ap.vehicle)
    row, state = plant.row, plant.start_state()
    physics = sum(seconds_per_call(lambda n=n: integrate(0.0, 2.0, 0.5, 30.0, 0.001, n, row, state))
                  for n in (2, 3)) / 2
    sensor = FaultInjector(DepthSensor(DepthSensorModel()), ap, ap.config.power.thrusters, ap.vehicle.N)
    reading = seconds_per_call(lambda: sensor.read(1.0, 2.0, 0.5))
    transport = MavlinkUdp(("127.0.0.1", 0), [], sysid=1)
    try:
        messages = [m for build in BUILDERS.values() for m in build(ap.state)]
        per_message = seconds_per_call(lambda: [transport.pack(m) for build in BUILDERS.values()
                                                for m in build(ap.state)]) / len(messages)
    finally:
        transport.close()
    return {"firmware_tick": firmware, "physics_between_ticks": physics * 1e6, "sensor_read": reading * 1e6,
            "messages_build_and_pack": per_message * messages_per_tick * 1e6}


def _streams(tree: Path, python: str) -> dict:
    """The best of ROUNDS streams runs of one checkout, with its CPU per tick and that tick's parts."""
    best = max((_fly(STREAMS_S, tree, python) for _ in range(ROUNDS)), key=lambda r: r["summary"]["real_time_factor"])
    startup_cpu_s = _fly(0.0, tree, python)["sitl_cpu_s"]
    ticks = best["summary"]["simulated_s"] * AUTOPILOT_HZ
    best["cpu_per_tick_us"] = (best["sitl_cpu_s"] - startup_cpu_s) / ticks * 1e6
    best["messages_per_tick"] = sum(best["messages"].values()) / ticks
    best["per_tick_parts_us"] = json.loads(run_python(python, PARTS.format(
        messages_per_tick=best["messages_per_tick"], simulated_s=best["summary"]["simulated_s"]), tree))
    return best


def run() -> Result:
    began = time.perf_counter()
    base = checkout(BASELINE)
    sides = {"new": (sys.executable, REPO), "baseline": (python_of(base), base)}
    idle: dict[str, list[dict]] = {name: [] for name in sides}
    for _ in range(ROUNDS):
        for name, (python, tree) in sides.items():
            idle[name].append(json.loads(run_python(python, IDLE.format(duration=IDLE_S), tree)))
    best = {name: max(runs, key=lambda r: r["rtf"]) for name, runs in idle.items()}
    best["plain_python"] = json.loads(run_python(sys.executable, IDLE.format(duration=PLAIN_IDLE_S), REPO,
                                                 NUMBA_DISABLE_JIT="1"))
    profile = json.loads(run_python(sys.executable, PROFILE.format(duration=IDLE_S), REPO))
    streams = {name: _streams(tree, python) for name, (python, tree) in sides.items()}
    rtf = {name: r["rtf"] for name, r in best.items()}
    s_rtf = {name: r["summary"]["real_time_factor"] for name, r in streams.items()}
    share = streams["new"]["station_cpu_share"]
    details = {"baseline": BASELINE, "rounds": ROUNDS, "idle_simulated_s": IDLE_S, "plain_idle_simulated_s":
               PLAIN_IDLE_S, "streams_simulated_s": STREAMS_S, "idle": best, "idle_runs": idle,
               "idle_profile_after": profile, "streams": streams}
    base_idle = f"{BASELINE}: {rtf['baseline']:.0f}x"
    base_streams = f"{BASELINE}: {s_rtf['baseline']:.0f}x"
    figures = [
        Figure("idle real-time factor (armed, 12 m dive then hold, no link)", rtf["new"], "x", base_idle,
               f">= {IDLE_TARGET_RTF:g}x", rtf["new"] >= IDLE_TARGET_RTF),
        Figure("idle real-time factor / baseline's", rtf["new"] / rtf["baseline"], "x", base_idle,
               f">= {IDLE_TARGET_RATIO:g}x", rtf["new"] / rtf["baseline"] >= IDLE_TARGET_RATIO),
        Figure("idle real-time factor / NUMBA_DISABLE_JIT=1's", rtf["new"] / rtf["plain_python"], "x",
               f"plain Python: {rtf['plain_python']:.0f}x", "report", None),
        Figure("idle CPU per simulated second", best["new"]["cpu_s"] / best["new"]["simulated_s"] * 1e3, "ms",
               f"{BASELINE}: {best['baseline']['cpu_s'] / best['baseline']['simulated_s'] * 1e3:.2f} ms", "report",
               None),
        Figure(f"default streams to a pymavlink client, real-time factor (client CPU share {share:.0%})",
               s_rtf["new"], "x", base_streams, "report", None),
        Figure("default streams, real-time factor / baseline's", s_rtf["new"] / s_rtf["baseline"], "x", base_streams,
               f">= {STREAMS_TARGET_RATIO:g}x", s_rtf["new"] / s_rtf["baseline"] >= STREAMS_TARGET_RATIO),
        Figure("default streams, SITL CPU per autopilot tick", streams["new"]["cpu_per_tick_us"], "us",
               f"{BASELINE}: {streams['baseline']['cpu_per_tick_us']:.2f} us", "report", None),
    ]
    notes = [f"{name}: only {r['armed_share']:.0%} of the HEARTBEATs were armed: the run did not fly throughout"
             for name, r in streams.items() if r["armed_share"] < 0.95]
    return Result("sitl_speed", figures, details, notes, time.perf_counter() - began)


if __name__ == "__main__":
    result = run()
    print_figures(result)
    print(f"  written to {result.write()}")
