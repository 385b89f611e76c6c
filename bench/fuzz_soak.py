"""A longer fuzz run: hostile datagrams at a steady rate for a bounded time while the vehicle dives back
and forth at speedup 5, on 127.0.0.1. Prints what was sent, what the vehicle dropped and why, how each
dive's arrival compares with its plan, how many commands of a real client were answered, and the loop's
timing from the exit summary.

Usage: python -m bench.fuzz_soak [--seconds 60] [--rate 8000] [--speedup 5] [--seed 1]
(--rate 0: the same dives without fuzz, the baseline)
"""

from __future__ import annotations

import argparse
import random
import time

from bench.sitl_support import summary_of
from firmware_sim.control.planner import plan
from tests.support.ground_station import Gcs, running
from tests.support.ground_station import mavlink2 as M
from tests.support.reliability_rig import Flood, exit_drops, fly, hostile_datagrams, udp_address
from uvsitl.config import load_config

DEPTHS_M = (8.0, 3.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="wall seconds of fuzz (default 60)")
    ap.add_argument("--rate", type=float, default=8000.0, help="hostile datagrams per second (default 8000)")
    ap.add_argument("--speedup", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    config = load_config()
    datagrams = hostile_datagrams(random.Random(a.seed), int(a.seconds * a.rate))
    errors_s, latencies_ms, asked, z = [], [], 0, 0.0
    with running(speedup=a.speedup) as sitl, Gcs(sitl) as gcs:
        flood = Flood(udp_address(sitl.ready["mavlink"]), datagrams, max(a.rate, 1.0))
        gcs.dive(DEPTHS_M[0], position_hz=50.0)
        flood.start()
        began, leg = time.monotonic(), 0
        while time.monotonic() - began < a.seconds:
            target = DEPTHS_M[leg % 2]
            if leg:
                gcs.goto_depth(target)
            planned = plan(z, 0.0, target, config.vehicle(), config.thrust(), config.planner()).t_end
            errors_s.append(fly(gcs, target, timeout_s=120).duration_s - planned)
            gcs.collect(2.0 / a.speedup)  # settle before the next leg
            z, leg = target, leg + 1
            asked += 1
            sent_at = time.monotonic()
            try:
                gcs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout=1.0)
                latencies_ms.append((time.monotonic() - sent_at) * 1e3)
            except AssertionError:
                pass
        flood.stop()
        wall = time.monotonic() - began
        sent = flood.sent
    drops, loop = exit_drops(sitl.output), summary_of(sitl.figures)
    print(f"fuzz: {sent} datagrams in {wall:.1f} s wall ({sent / wall:.0f}/s), speedup {a.speedup:g}, seed {a.seed}")
    print(f"dropped by the vehicle: {sum(drops.values())} frames: "
          + " ".join(f"{k}={v}" for k, v in drops.items()))
    print(f"dives: {len(errors_s)}, duration (moved 5 mm -> within 2 cm, simulated) minus plan (s): "
          f"max |e| {max(map(abs, errors_s)):.3f}, "
          f"all: {' '.join(f'{e:+.3f}' for e in errors_s)}")
    print(f"commands of the real client answered: {len(latencies_ms)} of {asked} (1 s timeout, no resend), "
          f"COMMAND_ACK after max {max(latencies_ms, default=float('nan')):.1f} ms (wall)")
    print("loop: " + ", ".join(f"{k} {v:g}" for k, v in loop.items()))


if __name__ == "__main__":
    main()
