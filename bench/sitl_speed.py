"""SITL speed: the real-time factor `uvsitl run --speedup max` holds at the default rates (physics 1000 Hz,
autopilot 400 Hz) with ArduSub's default streams going to a connected ground station, during a 12 m dive.

Baseline, measured in the same run: the offline closed loop (uvsitl.simulate.simulate: the same plant
and controller at 1000 Hz, no firmware, no I/O), as a real-time factor. ArduPilot's own test suite runs
its sub at 100x. A second run under cProfile says where the loop's time goes.

The station's heartbeats come every 0.1 s of wall time, tens of simulated seconds at these speeds, so the
GCS failsafe is off for the run (FS_GCS_ENABLE 0): the vehicle must stay armed and flying the whole time,
and the share of armed HEARTBEATs in the JSON shows it did.
"""

from __future__ import annotations

import pstats
import tempfile
import time
from pathlib import Path

from bench.common import Figure, Result
from bench.sitl_support import Station, parse_summary, sitl
from firmware_sim.planner import plan
from uvsitl.config import load_config
from uvsitl.plant import PlantParams
from uvsitl.simulate import simulate

SIMULATED_S = 300.0
PROFILED_S = 100.0
TARGET_RTF = 500.0
ARDUPILOT_RTF = 100.0


def _fly(simulated_s: float, profile_to: str | None = None) -> tuple[dict, dict[str, int], float]:
    """The run's summary, the messages the station received by type, and the share of them armed HEARTBEATs."""
    proc = sitl("max", simulated_s, profile_to, settings=("failsafe.gcs_enable=0",))
    with proc:
        station = Station(proc.mavlink_url)
        try:
            station.arm_guided()
            station.dive_to(12.0)
            deadline = time.monotonic() + 600.0
            while proc._proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
        finally:
            station.close()
    armed = station.armed_heartbeats / max(1, station.counts.get("HEARTBEAT", 0))
    return parse_summary(list(proc.output)), dict(station.counts), armed


def _offline_rtf() -> float:
    config = load_config()
    vehicle = config.vehicle()
    traj = plan(0.0, 0.0, 12.0, vehicle, config.thrust(), config.planner())
    dt, seconds = 0.001, 10.0
    began = time.process_time()
    simulate(traj, vehicle, config.controller(), config.thrust(), config.power(), PlantParams.nominal(vehicle),
             dt, seconds)
    return seconds / (time.process_time() - began)


def _top(profile: str, count: int = 10) -> list[str]:
    stats = pstats.Stats(profile)
    rows = sorted(stats.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:count]
    total = sum(v[2] for v in stats.stats.values())
    return [f"{tt / total:6.1%} tottime {tt:7.3f} s  {Path(f).name}:{line}({name})"
            for (f, line, name), (_, _, tt, _, _) in rows]


def run() -> Result:
    began = time.perf_counter()
    baseline_rtf = _offline_rtf()
    summary, counts, armed = _fly(SIMULATED_S)
    with tempfile.TemporaryDirectory() as tmp:
        profile = str(Path(tmp) / "sitl.prof")
        _fly(PROFILED_S, profile)
        top = _top(profile)
    rtf = summary["real_time_factor"]
    details = {"summary": summary, "messages_received": counts,
               "messages_per_simulated_s": sum(counts.values()) / summary["simulated_s"],
               "armed_heartbeat_share": armed, "offline_closed_loop_rtf": baseline_rtf, "profile_top_tottime": top}
    baseline = f"offline simulate() at 1000 Hz: {baseline_rtf:.0f}x; ArduPilot's sub in its test suite: 100x"
    figures = [
        Figure("real-time factor, --speedup max, default streams to a client", rtf, "x", baseline,
               f">= {TARGET_RTF:g}x", rtf >= TARGET_RTF),
        Figure("SITL / ArduPilot test-suite sub (100x)", rtf / ARDUPILOT_RTF, "x", baseline, "> 1", rtf > ARDUPILOT_RTF),
        Figure("SITL / offline closed loop", rtf / baseline_rtf, "x", baseline, "report", None),
    ]
    notes = [] if armed >= 0.95 else [f"only {armed:.0%} of the HEARTBEATs were armed: the run did not fly throughout"]
    notes += [] if rtf >= TARGET_RTF else [f"real-time factor {rtf:.0f}x misses {TARGET_RTF:g}x; most time in: "
                                           + "; ".join(line.split(" s  ", 1)[1] for line in top[:5])]
    return Result("sitl_speed", figures, details, notes, time.perf_counter() - began)
