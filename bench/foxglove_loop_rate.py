"""The real-time factor of `uvsitl run --speedup max` without Foxglove, with `--foxglove` and a subscribed
client, and with `--mcap` (every MAVLink frame recorded too); interleaved rounds, medians, same run.

Run: .venv/bin/python -m bench.foxglove_loop_rate [--rounds R] [--duration S]
The baseline is the run without Foxglove, measured in the same round.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import threading
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from bench.common import Figure, Result
from bench.sitl_support import summary_of
from gcs_tools.simulator.launcher import SitlProcess

VARIANTS = {"off": [], "foxglove+client": ["--foxglove", "0"], "mcap": ["--mcap", "{tmp}"]}


def _subscribe_all(url: str, counted: list[int]) -> None:
    """A Foxglove protocol client that subscribes to every advertised channel and counts message data."""
    try:
        with connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:
            for message in ws:
                if isinstance(message, str) and json.loads(message)["op"] == "advertise":
                    channels = json.loads(message)["channels"]
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": c["id"], "channelId": c["id"]} for c in channels]}))
                elif isinstance(message, bytes):
                    counted[0] += 1
    except (ConnectionClosed, OSError):
        pass


def run_once(variant: str, duration_s: float, tmp: str) -> dict:
    proc = SitlProcess(args=["--speedup", "max", "--duration", f"{duration_s:g}",
                             *(a.format(tmp=tmp) for a in VARIANTS[variant])], speedup=1.0, ready_timeout_s=60.0)
    counted = [0]
    with proc:
        if "foxglove" in proc.ready:
            threading.Thread(target=_subscribe_all, args=(proc.ready["foxglove"], counted), daemon=True).start()
        deadline = time.monotonic() + 600.0
        while proc._proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
    return {**summary_of(proc.figures), "client_messages": counted[0]}


def measure(rounds: int, duration_s: float) -> dict:
    runs: dict[str, list[dict]] = {v: [] for v in VARIANTS}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(rounds):
            for v in VARIANTS:
                runs[v].append(run_once(v, duration_s, f"{tmp}/run.mcap"))
    return {v: {"real_time_factor": statistics.median(r["real_time_factor"] for r in rs),
                "client_messages": statistics.median(r["client_messages"] for r in rs)} for v, rs in runs.items()}


def run() -> Result:
    """The figures for `python -m bench`: real-time factor with Foxglove (and MCAP) against without."""
    began = time.perf_counter()
    r = measure(3, 60.0)
    off = r["off"]["real_time_factor"]
    figures = [Figure(f"real-time factor at --speedup max, {v} / off", r[v]["real_time_factor"] / off, "x",
                      f"off {off:.0f}x", "report", None) for v in VARIANTS if v != "off"]
    return Result("foxglove_loop_rate", figures, details=r, elapsed_s=time.perf_counter() - began)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run (default 60)")
    args = p.parse_args(argv)
    print(json.dumps(measure(args.rounds, args.duration)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
