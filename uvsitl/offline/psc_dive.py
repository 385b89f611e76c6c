"""Offline dive flown by ArduSub's depth controller (firmware_sim.control.ardusub_psc) beside the SMC's, same plant.

A GUIDED position target at the goal depth from rest at the surface, the controller at ArduSub's 400 Hz fast
loop seeing the true depth, rate and acceleration, the plant (uvsitl.offline.simulate.plant_from_config, ideal
thrusters) integrated with RK4 under each loop's thrust. The SMC flies the same goal through uvsitl.offline.simulate.
Both are summed up with the same figures: arrival within a tolerance, overshoot, electrical energy (the
firmware's power model of the thrust) and the RMS depth error of a hold window.

    python -m uvsitl.offline.psc_dive --target 12 [--duration 80] [--hold-from 20] [--param accz_p=2 ...]
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import fields, replace

import numpy as np

from firmware_sim.control import ardusub_psc as psc
from firmware_sim.control.energy import electrical_power_w
from uvsitl.cli.options import finite_float, print_json
from uvsitl.config import Config, load_config
from uvsitl.world.plant import integrate
from uvsitl.offline.simulate import plant_from_config, simulate_dive

LOOP_HZ = 400.0     # SCHED_LOOP_RATE
PLANT_STEPS = 5     # RK4 steps of the plant per fast loop
TOLERANCE_M = 0.1   # arrival: within this of the goal from then on


def fly_psc_dive(config: Config, target_m: float, duration_s: float, params: psc.PscParams,
                 limits: psc.SpeedLimits = psc.GUIDED_LIMITS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, z, U) each fast loop of a GUIDED dive from rest at 0 to target_m (m, down) for duration_s (s)."""
    dt, thrust = 1.0 / LOOP_HZ, config.thrust()
    plant = plant_from_config(config)
    row, plant_state = plant.row, plant.start_state()
    q = params.row()
    x = psc.new_state(q)
    z = v = a = 0.0
    psc.engage(limits, z, v, a, q, x)
    psc.set_depth_goal(target_m, x)
    steps = int(round(duration_s * LOOP_HZ))
    t, depth, force = np.arange(steps) * dt, np.empty(steps), np.empty(steps)
    for k in range(steps):
        depth[k] = z
        force[k] = psc.guided_step(z, v, a, dt, thrust.max_n, thrust.min_n, q, x)
        z, v, a = integrate(t[k], z, v, force[k], dt / PLANT_STEPS, PLANT_STEPS, row, plant_state)
    return t, depth, force


def dive_figures(t: np.ndarray, z: np.ndarray, u: np.ndarray, target_m: float, config: Config,
                 hold_from_s: float) -> dict:
    """Arrival (s: from then on within TOLERANCE_M; nan if never), overshoot past the goal (m), electrical energy
    over the run and up to the arrival (J), the hold window's RMS |z - target| (m) and the thrust's range (N)."""
    table = config.power().table
    dt = np.diff(t, append=2 * t[-1] - t[-2])
    energy = np.cumsum([electrical_power_w(float(f), table) for f in u] * dt)
    outside = np.nonzero(np.abs(z - target_m) > TOLERANCE_M)[0]
    last = outside[-1] + 1 if outside.size else 0
    arrival = float(t[last]) if last < t.size else math.nan
    hold = t >= hold_from_s
    return {"arrival_time_s": arrival, "overshoot_m": float(max(np.max(z - target_m), 0.0)),
            "energy_j": float(energy[-1]), "energy_to_arrival_j": float(energy[last]) if last < t.size else math.nan,
            "hold_rms_m": float(np.sqrt(np.mean((z[hold] - target_m) ** 2))) if hold.any() else math.nan,
            "thrust_min_n": float(np.min(u)), "thrust_max_n": float(np.max(u))}


def psc_params(assignments: list[str]) -> psc.PscParams:
    """PscParams with NAME=VALUE assignments (PscParams' field names) applied; ValueError names a bad one."""
    known = {f.name for f in fields(psc.PscParams)}
    values = {}
    for item in assignments:
        name, _, text = item.partition("=")
        if name not in known:
            raise ValueError(f"--param {item!r}: unknown name (one of {', '.join(sorted(known))})")
        values[name] = finite_float(text)
    return replace(psc.PscParams(), **values)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m uvsitl.offline.psc_dive", description=__doc__.splitlines()[0])
    p.add_argument("--target", type=finite_float, required=True, metavar="Z", help="goal depth (m, down)")
    p.add_argument("--duration", type=finite_float, default=80.0, metavar="S", help="simulated time (s)")
    p.add_argument("--hold-from", type=finite_float, default=20.0, metavar="S", help="hold window start (s)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="a PSC parameter")
    args = p.parse_args(argv)
    try:
        params = psc_params(args.param)
    except (ValueError, argparse.ArgumentTypeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if not (0.0 < args.target and 0.0 < args.hold_from < args.duration):
        print("error: need 0 < --target and 0 < --hold-from < --duration", file=sys.stderr)
        return 2
    config = load_config()
    t, z, u = fly_psc_dive(config, args.target, args.duration, params)
    smc = simulate_dive(config, args.target, duration_s=args.duration)
    print_json({"ardusub_psc": dive_figures(t, z, u, args.target, config, args.hold_from),
                "smc": dive_figures(smc.t, smc.z, smc.thrust, args.target, config, args.hold_from),
                "smc_planned_arrival_s": smc.trajectory.t_end})
    return 0


if __name__ == "__main__":
    sys.exit(main())
