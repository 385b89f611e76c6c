"""MAVLink over Zenoh: COMMAND_LONG -> COMMAND_ACK over Zenoh against UDP, and the deadline misses
of a fleet of 8 at --speedup 1 against one vehicle alone, all in the same run.

Run: .venv/bin/python -m bench.zenoh_mavlink [--acks N] [--duration S] [--count N] [--rounds R]

Latency: one `uvsitl run --zenoh-mavlink --speedup 1` (Zenoh listening on a free loopback port); two ground
stations on it, one over UDP and one over Zenoh (gcs_tools.client.zenoh_link, a client session straight to the
vehicle), take turns sending a harmless COMMAND_LONG (SET_MESSAGE_INTERVAL) and timing its COMMAND_ACK.
Fleet: `uvsitl fleet --count 1`, then `--count 8`, each at --speedup 1 for --duration simulated seconds
through the fleet's own router, with --summary-dir; every vehicle's deadline misses (ticks later than
sitl.miss_tolerance_s) and tick lateness come from its --summary-json. Once the fleet is ready a watcher
subscribes to every vehicle's mavlink/out (a dashboard of the fleet), so each vehicle packs, encodes and
publishes every frame as JSON; the misses include each vehicle's start, while the others start too. The
two fleets take turns for --rounds rounds and each reports its best round (other load only adds misses).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import Figure, Result, print_figures
from bench.sitl_support import Station, mavlink2
from gcs_tools.simulator.launcher import SitlProcess
from gcs_tools.client.zenoh_keys import MavlinkKeys
from gcs_tools.client.zenoh_link import open_session

ACKS = 200
FLEET = 8
DURATION_S = 20.0
ROUNDS = 2
FLEET_TIMEOUT_S = 240.0


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def _pcts(seconds: list[float]) -> dict[str, float]:
    ms = np.asarray(seconds) * 1e3
    return {"p50_ms": float(np.percentile(ms, 50)), "p99_ms": float(np.percentile(ms, 99)), "max_ms": float(ms.max())}


def ack_latency(acks: int) -> dict[str, dict[str, float]]:
    """COMMAND_ACK latency percentiles over UDP and over Zenoh, the two stations interleaved on one vehicle."""
    proc = SitlProcess(["--zenoh-listen", free_endpoint(), "--zenoh-mavlink", "--speedup", "1"], ready_timeout_s=60.0,
                       zenoh=True)
    with proc:
        stations = {"udp": Station(proc.mavlink_url), "zenoh": Station(proc.ready["zenoh_mavlink"])}
        times: dict[str, list[float]] = {name: [] for name in stations}
        try:
            for _ in range(acks):
                for name, station in stations.items():
                    latency, _ = station.command(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL,
                                                 mavlink2.MAVLINK_MSG_ID_ATTITUDE, 1e5)
                    times[name].append(latency)
                    time.sleep(0.01)
        finally:
            for station in stations.values():
                station.close()
    return {name: _pcts(t) for name, t in times.items()}


def fleet_run(count: int, duration_s: float) -> dict:
    """Deadline misses and tick lateness of every vehicle of a `uvsitl fleet --count count` at speedup 1, with
    a watcher on every vehicle's mavlink/out."""
    router = free_endpoint()
    watched = [0]
    with tempfile.TemporaryDirectory(prefix="uvsitl-fleet-bench-") as folder:
        began = time.monotonic()
        fleet = subprocess.Popen([sys.executable, "-m", "uvsitl.cli", "fleet", "--count", str(count), "--speedup", "1",
                                  "--duration", f"{duration_s:g}", "--zenoh-listen", router, "--summary-dir", folder],
                                 stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        try:
            if not any(line.startswith("uvsitl fleet ready:") for line in fleet.stdout):
                raise RuntimeError(f"fleet of {count} did not start (exit code {fleet.wait()})")
            with open_session([router]) as session:
                session.declare_subscriber(MavlinkKeys("uvsitl/*").json_out,
                                           lambda _: watched.__setitem__(0, watched[0] + 1))
                code = fleet.wait(FLEET_TIMEOUT_S)
        finally:
            if fleet.poll() is None:
                fleet.kill()
            fleet.stdout.close()
        if code != 0:
            raise RuntimeError(f"fleet of {count} exited with code {code}")
        wall_s = time.monotonic() - began
        runs = [json.loads(p.read_text()) for p in sorted(Path(folder).glob("vehicle-*.json"))]
    if len(runs) != count:
        raise RuntimeError(f"fleet of {count}: {len(runs)} vehicles left a summary")
    late = [r["lateness"] for r in runs]
    return {"vehicles": count, "wall_s": wall_s, "load_avg_1min": os.getloadavg()[0],
            "deadline_misses_total": sum(x["deadline_misses"] for x in late),
            "deadline_misses_worst": max(x["deadline_misses"] for x in late),
            "ticks_per_vehicle": late[0]["ticks"],
            "lateness_p99_ms_worst": max(x["p99_ms"] for x in late),
            "lateness_p50_ms_median": float(np.median([x["p50_ms"] for x in late])),
            "zenoh_frames_sent_per_vehicle": float(np.mean([r["frames"]["zenoh"]["sent"] for r in runs])),
            "json_samples_watched": watched[0]}


def measure(acks: int, count: int, duration_s: float, rounds: int) -> Result:
    began = time.perf_counter()
    latency = ack_latency(acks)
    runs: dict[int, list[dict]] = {1: [], count: []}
    for _ in range(rounds):
        for n in runs:
            runs[n].append(fleet_run(n, duration_s))
    alone, fleet = (min(runs[n], key=lambda r: r["deadline_misses_total"]) for n in (1, count))
    udp, zen = latency["udp"], latency["zenoh"]
    ref = f"UDP on the same vehicle: p50 {udp['p50_ms']:.3f} ms, p99 {udp['p99_ms']:.3f} ms"
    ticks = alone["ticks_per_vehicle"]
    alone_ref = f"one vehicle alone: {alone['deadline_misses_total']} misses of {ticks} ticks"
    figures = [
        Figure("COMMAND_LONG -> ACK over Zenoh p50", zen["p50_ms"], "ms", ref, "report", None),
        Figure("COMMAND_LONG -> ACK over Zenoh p99", zen["p99_ms"], "ms", ref, "report", None),
        Figure("ACK p50, Zenoh / UDP", zen["p50_ms"] / udp["p50_ms"], "x", ref, "report", None),
        Figure(f"deadline misses per vehicle, fleet of {count} (mean)", fleet["deadline_misses_total"] / count,
               "ticks", alone_ref, "report", None),
        Figure(f"deadline misses, worst vehicle of {count}", fleet["deadline_misses_worst"], "ticks", alone_ref,
               "report", None),
        Figure(f"tick lateness p99, worst vehicle of {count}", fleet["lateness_p99_ms_worst"], "ms",
               f"one vehicle alone: {alone['lateness_p99_ms_worst']:.3f} ms", "report", None),
    ]
    details = {"command_ack": latency, "acks": acks, "fleet": fleet, "alone": alone, "duration_s": duration_s,
               "rounds": {"alone": runs[1], "fleet": runs[count]}}
    notes = [f"{os.cpu_count()} CPUs: a fleet of {count} at speedup 1 shares them, so its misses are the machine's "
             "as much as the link's; the load average is in the details."]
    return Result("zenoh_mavlink", figures, details, notes, time.perf_counter() - began)


def run() -> Result:
    """The benchmark with its defaults (python -m bench zenoh_mavlink)."""
    return measure(ACKS, FLEET, DURATION_S, ROUNDS)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--acks", type=int, default=ACKS, help=f"commands timed on each link (default {ACKS})")
    p.add_argument("--count", type=int, default=FLEET, help=f"vehicles in the fleet (default {FLEET})")
    p.add_argument("--duration", type=float, default=DURATION_S,
                   help=f"simulated seconds each fleet flies at speedup 1 (default {DURATION_S:g})")
    p.add_argument("--rounds", type=int, default=ROUNDS, help=f"turns of the two fleets (default {ROUNDS})")
    args = p.parse_args(argv)
    result = measure(args.acks, args.count, args.duration, args.rounds)
    result.write()
    print_figures(result)
    print(json.dumps(result.details, indent=2))
    return 0


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.exit(main())
