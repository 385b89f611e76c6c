"""Zenoh telemetry on loopback: publish-to-receive latency and the cost on the loop thread, with raw baselines.

Run: .venv/bin/python -m bench.zenoh_latency [--samples N] [--json]   (or python -m bench zenoh_latency)

- latency: ZenohTelemetry.publish_telemetry() -> subscriber callback (through the bounded queue and the
  publisher thread), against a raw zenoh Publisher.put() -> callback of the same JSON, and a raw get()
  round trip to the <prefix>/state queryable; one sample every --period-ms so queueing is not measured.
- loop cost: microseconds the caller spends in publish_telemetry() (every call due), one call a period
  as the loop makes them and back to back, against json.dumps + Publisher.put() on the caller's thread,
  and against a call that the rate limit skips.
The subscriber is a second process (a peer connected to the vehicle's endpoint), both on 127.0.0.1
with multicast scouting off; send and receive times are CLOCK_MONOTONIC, shared by the two processes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from bench.common import Figure, Result
from uvsitl.config import load_config
from uvsitl.links.zenoh_settings import resolve_settings
from uvsitl.links.zenoh_telemetry import ZenohTelemetry


BENCH_SAMPLES = 500  # per latency figure in `python -m bench` (about 15 s)


def snapshot(t: float) -> dict:
    """A telemetry snapshot of the contract's shape (values do not matter, size does)."""
    return {"time_s": t, "depth_m": 3.2, "velocity_mps": 0.41, "accel_mps2": -0.02, "thrust_n": 46.0,
            "z_d_m": 3.21, "v_d_mps": 0.41, "a_d_mps2": 0.0, "s_mps": 0.003, "mode": "GUIDED", "armed": True,
            "target_depth_m": 10.0, "energy_j": 812.5, "battery_remaining_pct": 98.7, "battery_voltage_v": 16.1,
            "failsafe": None}


def open_peer(connect: list[str]) -> zenoh.Session:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def percentiles_us(values_ns: list[int]) -> dict[str, float]:
    a = np.asarray(values_ns, dtype=float) / 1e3
    if a.size == 0:
        return {"p50_us": float("nan"), "p99_us": float("nan"), "n": 0}
    return {"p50_us": float(np.percentile(a, 50)), "p99_us": float(np.percentile(a, 99)), "n": int(a.size)}


def subscriber(endpoint: str, gets: int) -> int:
    """Child process: receive-minus-send times (CLOCK_MONOTONIC is shared by processes) until bench/done,
    then get() round trips to the state queryable; prints one JSON object."""
    latencies: dict[str, list[int]] = {}
    done = threading.Event()

    def on_sample(sample: zenoh.Sample) -> None:
        now = time.monotonic_ns()
        key = str(sample.key_expr)
        if key == "bench/done":
            done.set()
        elif (sent_ns := json.loads(sample.payload.to_bytes())["sent_ns"]) is not None:
            latencies.setdefault(key, []).append(now - sent_ns)

    with open_peer([endpoint]) as session:
        session.declare_subscriber("**", on_sample)
        print("ready", flush=True)
        done.wait(120)
        rtts = []
        for _ in range(gets):
            t0 = time.monotonic_ns()
            list(session.get("uvsitl/1/state", timeout=5))
            rtts.append(time.monotonic_ns() - t0)
    print(json.dumps({**{k: percentiles_us(v) for k, v in latencies.items()}, "get": percentiles_us(rtts)}), flush=True)
    return 0


def wait_matched(*publishers: zenoh.Publisher) -> None:
    deadline = time.monotonic() + 10
    while not all(p.matching_status.matching for p in publishers):
        if time.monotonic() > deadline:
            raise SystemExit("the subscriber never matched")
        time.sleep(0.01)


def burst_us(fn, n: int) -> float:
    """Mean time per call of n calls back to back (us)."""
    t0 = time.perf_counter_ns()
    for i in range(n):
        fn(i)
    return (time.perf_counter_ns() - t0) / n / 1e3


def paced_us(fn, n: int, period_s: float) -> dict[str, float]:
    """p50/p99 of the time of single calls made one every period_s, as a fixed-rate loop makes them (us)."""
    times = []
    for i in range(n):
        t0 = time.perf_counter_ns()
        fn(i)
        times.append(time.perf_counter_ns() - t0)
        time.sleep(period_s)
    return percentiles_us(times)


def pct_line(label: str, fig: dict, note: str = "") -> str:
    extra = f", {note}" if note else ""
    return f"  {label:34s} p50 {fig['p50_us']:8.1f} us   p99 {fig['p99_us']:8.1f} us   (n={fig['n']}{extra})"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=1000, help="samples per latency figure (default 1000)")
    p.add_argument("--period-ms", type=float, default=10.0,
                   help="wall time between samples (default 10: 20 Hz of simulated time at speedup 5)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.add_argument("--subscriber", metavar="ENDPOINT", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.subscriber:
        return subscriber(args.subscriber, min(args.samples, 500))
    results = measure(args.samples, args.period_ms)
    if args.json:
        print(json.dumps(results))
        return 0
    n, cost = args.samples, results["caller_cost_us"]
    print(f"zenoh on loopback, publisher and subscriber in two processes, {n} samples, "
          f"one every {args.period_ms:g} ms")
    print(pct_line("publish_telemetry -> subscriber", results["latency_publish_telemetry"]))
    print(pct_line("raw Publisher.put -> subscriber", results["latency_raw_put_baseline"], "baseline"))
    print(pct_line("raw get() round trip to /state", results["get_round_trip_state"], "baseline"))
    print(f"caller-thread time of one call, one call every {args.period_ms:g} ms (as the loop calls it)")
    print(pct_line("publish_telemetry, due", cost["paced_publish_telemetry_due"]))
    print(pct_line("json.dumps + put on the caller", cost["paced_json_and_put_on_caller_thread"], "baseline"))
    print(f"caller-thread mean time per call, {n} calls back to back")
    print(f"  publish_telemetry, due            {cost['burst_publish_telemetry_due']:8.2f} us")
    print(f"  publish_telemetry, rate-limited   {cost['burst_publish_telemetry_rate_limited']:8.2f} us")
    print(f"  json.dumps + put on the caller    {cost['burst_json_and_put_on_caller_thread']:8.2f} us   (baseline)")
    print(f"  (building the snapshot dict       {cost['burst_building_the_snapshot_dict']:8.2f} us, included above)")
    print(f"  dropped (queue full): {results['dropped']}")
    return 0


def measure(n: int, period_ms: float) -> dict:
    """Latencies and caller-thread costs of n samples, one every period_ms (wall), with their baselines."""
    period_s = period_ms / 1e3
    rate_hz = 1000.0  # every sample due: one per millisecond of simulated time
    period = 1.0 / rate_hz
    config = load_config(None, ["zenoh.listen=[tcp/127.0.0.1:0]", f"zenoh.rate_hz={rate_hz}"])
    vehicle = ZenohTelemetry(resolve_settings(config, None, 0, 1))
    child = subprocess.Popen([sys.executable, "-m", "bench.zenoh_latency", "--subscriber", vehicle.endpoints()[0],
                              "--samples", str(n)], stdout=subprocess.PIPE, text=True, cwd=Path(__file__).parents[1])
    try:
        assert child.stdout.readline().strip() == "ready"
        raw = vehicle._session.declare_publisher("bench/raw", encoding=zenoh.Encoding.APPLICATION_JSON)
        done = vehicle._session.declare_publisher("bench/done")
        wait_matched(vehicle._publishers["telemetry"], raw, done)

        def via_telemetry(i: int) -> None:
            vehicle.publish_telemetry({**snapshot(i * period), "sent_ns": time.monotonic_ns()})

        def via_raw_put(i: int) -> None:
            raw.put(json.dumps({"version": 1, "sysid": 1, **snapshot(i * period),
                                "sent_ns": time.monotonic_ns()}).encode())

        for i in range(n):  # latency: one sample per period_s, both ways interleaved
            via_telemetry(i)
            time.sleep(period_s / 2)
            via_raw_put(i)
            time.sleep(period_s / 2)
        t = [(n + 10) * period]

        def due(i: int) -> None:  # sent_ns None: the subscriber leaves these out of the latency figures
            t[0] += period
            vehicle.publish_telemetry({**snapshot(t[0]), "sent_ns": None})

        def skipped(i: int) -> None:
            vehicle.publish_telemetry({**snapshot(t[0]), "sent_ns": None})

        def caller_put(i: int) -> None:
            raw.put(json.dumps({"version": 1, **snapshot(i * period), "sent_ns": None}).encode())

        cost = {
            "paced_publish_telemetry_due": paced_us(due, n, period_s),
            "paced_json_and_put_on_caller_thread": paced_us(caller_put, n, period_s),
            "burst_publish_telemetry_due": burst_us(due, n),
            "burst_publish_telemetry_rate_limited": burst_us(skipped, n),
            "burst_json_and_put_on_caller_thread": burst_us(caller_put, n),
            "burst_building_the_snapshot_dict": burst_us(lambda i: {**snapshot(t[0]), "sent_ns": None}, n),
        }
        time.sleep(0.5)
        done.put(b"")
        figures = json.loads(child.stdout.readline())
    finally:
        child.wait(60)
        vehicle.close()
    return {"samples": n, "period_ms": period_ms,
            "latency_publish_telemetry": figures.get("uvsitl/1/telemetry"),
            "latency_raw_put_baseline": figures.get("bench/raw"),
            "get_round_trip_state": figures["get"], "caller_cost_us": cost, "dropped": vehicle.dropped}


def run() -> Result:
    """The figures for `python -m bench`: latency p50/p99 against a raw put, loop-thread cost against json+put."""
    began = time.perf_counter()
    r = measure(BENCH_SAMPLES, 10.0)
    lat, raw = r["latency_publish_telemetry"], r["latency_raw_put_baseline"]
    cost = r["caller_cost_us"]
    due, caller = cost["paced_publish_telemetry_due"], cost["paced_json_and_put_on_caller_thread"]
    figures = [
        Figure("publish_telemetry -> subscriber p50", lat["p50_us"], "us", f"raw put p50 {raw['p50_us']:.0f} us",
               "report", None),
        Figure("publish_telemetry -> subscriber p99", lat["p99_us"], "us", f"raw put p99 {raw['p99_us']:.0f} us",
               "report", None),
        Figure("loop-thread cost of publish_telemetry p50", due["p50_us"], "us",
               f"json.dumps + put on the loop p50 {caller['p50_us']:.0f} us", "< baseline", due["p50_us"] < caller["p50_us"]),
    ]
    return Result("zenoh_latency", figures, details=r, elapsed_s=time.perf_counter() - began)


if __name__ == "__main__":
    sys.exit(main())
