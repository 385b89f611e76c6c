"""Firmware cost: CPU microseconds per Autopilot.tick with ArduSub's default streams, and the real-time factor
it allows at the SITL's 400 Hz autopilot rate.

Readings follow the planned 12 m dive exactly (a perfect plant), precomputed, so only the firmware is timed:
Autopilot.tick plus draining its outgoing messages. The baseline is the control math alone, one
Segment.sample and one smc_step per tick, which every tick of a dive must pay.
"""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from bench.common import Figure, Result, print_figures, seconds_per_call
from firmware_sim.autopilot import Autopilot
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.vehicle.readings import SensorReading
from firmware_sim.control.smc import smc_step

AUTOPILOT_HZ = 400
DIVE_M = 12.0
TARGET_SPEEDUP = 50.0     # firmware alone, at 400 Hz: leaves most of the budget to physics and I/O
RHO_G = 1000.0 * 9.80665
SURFACE_PA = 101325.0


def _command(ap: Autopilot, command: int, *params: float) -> None:
    p = [float(x) for x in params] + [0.0] * (7 - len(params))
    enc = mavlink2.MAVLink(None, 255, 190)
    dec = mavlink2.MAVLink(None, 1, 1)
    msg = dec.decode(bytearray(mavlink2.MAVLink_command_long_message(1, 1, command, 0, *p).pack(enc)))
    ap.handle_message(msg, 0, 0.0)


def diving_autopilot() -> tuple[Autopilot, list[SensorReading]]:
    """An armed GUIDED autopilot with a 12 m goal, and the readings of flying its plan perfectly."""
    ap = Autopilot(FirmwareConfig())
    _command(ap, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    _command(ap, mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)
    home = ap.config.position.home  # a reposition where the vehicle is: lat/lon 0,0 would be refused (ArduSub's)
    _command(ap, mavlink2.MAV_CMD_DO_REPOSITION, -1, 0, 0, 0, home.lat_deg, home.lon_deg, -DIVE_M)
    traj = ap.active_plan
    n = int((traj.t_end + 5.0) * AUTOPILOT_HZ)
    times = [k / AUTOPILOT_HZ for k in range(n)]
    z, v, _ = traj.sample(times)
    readings = [SensorReading(t, SURFACE_PA + RHO_G * float(zi), 15.0, float(vi)) for t, zi, vi in zip(times, z, v)]
    return ap, readings


def us_per_tick(readings_slice: slice) -> float:
    """Best-of CPU time per tick over a slice of the dive, each repeat on a fresh autopilot."""
    best = float("inf")
    for _ in range(5):
        ap, readings = diving_autopilot()
        part = readings[readings_slice]
        for r in readings[:readings_slice.start or 0]:
            ap.tick(r)
            ap.drain_outgoing()
        began = time.process_time()
        for r in part:
            ap.tick(r)
            ap.drain_outgoing()
        best = min(best, (time.process_time() - began) / len(part))
    return best * 1e6


def run() -> Result:
    began = time.perf_counter()
    ap, readings = diving_autopilot()
    traj = ap.active_plan
    moving = int(traj.t_end * AUTOPILOT_HZ)
    dive_us = us_per_tick(slice(0, moving))
    hold_us = us_per_tick(slice(moving, len(readings)))
    seg = traj.segments[0]
    cfg = ap.config
    math_us = seconds_per_call(lambda: (seg.sample(3.0), smc_step(2.0, 0.5, 2.0, 0.5, 0.1, cfg.vehicle,
                                                                     cfg.controller, cfg.thrust))) * 1e6
    speedup = 1e6 / (AUTOPILOT_HZ * dive_us)
    baseline = f"one Segment.sample + one smc_step: {math_us:.1f} us"
    figures = [
        Figure("CPU time per Autopilot.tick, 12 m dive, default streams", dive_us, "us", baseline,
               f"<= {1e6 / (AUTOPILOT_HZ * TARGET_SPEEDUP):g} us", speedup >= TARGET_SPEEDUP),
        Figure("CPU time per Autopilot.tick, holding depth", hold_us, "us", baseline, "informative", None),
        Figure("real-time factor of the firmware alone at 400 Hz", speedup, "x", baseline,
               f">= {TARGET_SPEEDUP:g}x", speedup >= TARGET_SPEEDUP),
    ]
    details = {"ticks_dive": moving, "ticks_hold": len(readings) - moving, "autopilot_hz": AUTOPILOT_HZ,
               "control_math_us": math_us, "overhead_us": dive_us - math_us}
    return Result("firmware_tick", figures, details, [], time.perf_counter() - began)


if __name__ == "__main__":
    result = run()
    print_figures(result)
    print(f"  written to {result.write()}")
