"""The fixed-rate loop of `uvsitl run` with Zenoh off, on, and on with a subscriber: rate and CPU, same run.

Run: .venv/bin/python -m bench.zenoh_loop_rate [--rounds R] [--duration S] [--json]

Each round runs every variant once, interleaved so a busy machine hurts them alike; the figures are the
medians over rounds. Two workloads:
- speedup max: how fast the loop can go (real-time factor = simulated s per wall s; loop rate =
  factor * sitl.autopilot_hz ticks per wall s) and the process's CPU seconds per simulated second;
- speedup 1: what a user sees in real time, the tick lateness p50/p99 and deadline misses the SITL
  reports on exit.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import socket
import statistics
import subprocess
import sys
import threading
import time

import zenoh

from bench.common import Figure, Result
from uvsitl.config import load_config

FACTOR = re.compile(r"real-time factor ([0-9.]+)x")
LATENESS = re.compile(r"tick lateness p50 ([0-9.]+) ms, p99 ([0-9.]+) ms.*deadline misses (\d+) of (\d+)")


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def run_sitl(variant: str, speedup: str, duration_s: float) -> dict:
    """One `uvsitl run`; the figures from its exit summary and its CPU time from wait4."""
    endpoint = free_endpoint()
    cmd = [sys.executable, "-m", "uvsitl.cli", "run", "--mavlink-listen", "udp:127.0.0.1:0", "--mavlink-out",
           "none", "--speedup", speedup, "--duration", f"{duration_s:g}"]
    cmd += ["--no-zenoh"] if variant == "off" else ["--zenoh-listen", endpoint]
    if variant == "on+subscriber+mirror":
        cmd += ["--set", "zenoh.mavlink_mirror=true"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    ready = threading.Event()

    def read() -> None:
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("uvsitl ready:"):
                ready.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    received = [0]
    session = None
    if variant.startswith("on+subscriber"):
        ready.wait(60)
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
        conf.insert_json5("listen/endpoints", "[]")
        conf.insert_json5("scouting/multicast/enabled", "false")
        session = zenoh.open(conf)
        session.declare_subscriber("uvsitl/**", lambda s: received.__setitem__(0, received[0] + 1))
    _, status, usage = os.wait4(proc.pid, 0)
    reader.join(5)
    if session is not None:
        session.close()
    text = "".join(lines)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"uvsitl run failed ({variant}):\n{text}")
    out = {"cpu_s": usage.ru_utime + usage.ru_stime, "received": received[0]}
    if (m := FACTOR.search(text)) is not None:
        out["real_time_factor"] = float(m.group(1))
    if (m := LATENESS.search(text)) is not None:
        out.update(lateness_p50_ms=float(m.group(1)), lateness_p99_ms=float(m.group(2)),
                   deadline_miss_pct=100.0 * int(m.group(3)) / int(m.group(4)))
    return out


def medians(runs: list[dict], startup_cpu_s: float, duration_s: float) -> dict:
    """Median figures of runs; CPU per simulated second net of the start-up CPU (a --duration 0 run)."""
    out = {k: statistics.median(r[k] for r in runs) for k in runs[0] if k != "cpu_s"}
    out["cpu_s_per_sim_s"] = statistics.median((r["cpu_s"] - startup_cpu_s) / duration_s for r in runs)
    return out


VARIANTS = ("off", "on", "on+subscriber", "on+subscriber+mirror")


def measure(rounds: int, duration_s: float, realtime_duration_s: float) -> dict:
    """Medians over interleaved rounds of every variant at --speedup max and at --speedup 1."""
    ap_hz = load_config()["sitl"]["autopilot_hz"]
    fast: dict[str, list[dict]] = {v: [] for v in VARIANTS}
    real: dict[str, list[dict]] = {v: [] for v in VARIANTS}
    startup: dict[str, list[float]] = {"off": [], "on": []}
    for _ in range(rounds):
        for v in startup:
            startup[v].append(run_sitl(v, "max", 0.0)["cpu_s"])
        for v in VARIANTS:
            fast[v].append(run_sitl(v, "max", duration_s))
            real[v].append(run_sitl(v, "1", realtime_duration_s))
    start_cpu = {v: statistics.median(startup["off" if v == "off" else "on"]) for v in VARIANTS}
    return {"rounds": rounds, "load_average": os.getloadavg(), "autopilot_hz": ap_hz,
            "startup_cpu_s": {v: statistics.median(c) for v, c in startup.items()},
            "speedup_max": {v: medians(r, start_cpu[v], duration_s) for v, r in fast.items()},
            "speedup_1": {v: medians(r, start_cpu[v], realtime_duration_s) for v, r in real.items()}}


def run() -> Result:
    """The figures for `python -m bench`: CPU per simulated second with Zenoh on (and a subscriber) against off."""
    began = time.perf_counter()
    r = measure(3, 60.0, 2.0)  # medians of 3 rounds: one stall of the shared machine no longer sets a figure
    fast = r["speedup_max"]
    off = fast["off"]["cpu_s_per_sim_s"] * 1e3
    figures = [Figure(f"loop CPU per simulated s, zenoh {v}", fast[v]["cpu_s_per_sim_s"] * 1e3, "ms",
                      f"zenoh off {off:.2f} ms", "report", None) for v in VARIANTS[1:]]
    figures.append(Figure("real-time factor at --speedup max, zenoh on+subscriber / off",
                          fast["on+subscriber"]["real_time_factor"] / fast["off"]["real_time_factor"], "x",
                          f"zenoh off {fast['off']['real_time_factor']:.0f}x", "report", None))
    return Result("zenoh_loop_rate", figures, details=r, elapsed_s=time.perf_counter() - began)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--duration", type=float, default=600.0, help="simulated seconds at speedup max (default 600)")
    p.add_argument("--realtime-duration", type=float, default=10.0, help="simulated seconds at speedup 1 (default 10)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    results = measure(args.rounds, args.duration, args.realtime_duration)
    ap_hz = results["autopilot_hz"]
    if args.json:
        print(json.dumps(results))
        return 0
    print(f"uvsitl run, medians of {args.rounds} interleaved rounds (load average at the end "
          f"{results['load_average'][0]:.1f}, {os.cpu_count()} CPUs)")
    sc = results["startup_cpu_s"]
    print(f"start-up CPU (subtracted below): zenoh off {sc['off']:.2f} s, on {sc['on']:.2f} s")
    print(f"speedup max, {args.duration:g} s simulated:")
    for v, r in results["speedup_max"].items():
        print(f"  zenoh {v:22s} factor {r['real_time_factor']:7.1f}x  loop {r['real_time_factor'] * ap_hz:9.0f} ticks/s"
              f"  CPU {r['cpu_s_per_sim_s'] * 1e3:6.2f} ms per simulated s  (samples received {r['received']:.0f})")
    print(f"speedup 1, {args.realtime_duration:g} s simulated:")
    for v, r in results["speedup_1"].items():
        print(f"  zenoh {v:22s} lateness p50 {r['lateness_p50_ms']:6.3f} ms  p99 {r['lateness_p99_ms']:6.3f} ms"
              f"  deadline misses {r['deadline_miss_pct']:5.2f} %  CPU {r['cpu_s_per_sim_s'] * 1e3:6.1f} ms per s")
    return 0


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.exit(main())
