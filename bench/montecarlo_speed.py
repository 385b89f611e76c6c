"""Monte-Carlo speed: vehicle-steps per second of the compiled engine against a loop of simulate() calls.

Both fly the paper's 12 m dive at the default 1 ms step with random plants of the 75 % case; the
baseline replays some of the same draws one by one with uvsitl.offline.simulate.simulate, and the first
runs of both are compared (they must agree to 1e-9). Each side's time is its best of REPEATS; the
engine's CPU time includes all its threads'. The speedup over the loop is given both ways: on the
wall clock (what a user waits for; the engine uses both cores, the loop one) and per CPU-second (the work
each does, cores aside).
"""

from __future__ import annotations

import math
import os
import resource
import time
from collections.abc import Callable

import numpy as np

from bench.common import Figure, Result
from firmware_sim.control.planner import plan
from uvsitl.config import load_config
from uvsitl.offline.montecarlo import draw_plants, fly, plant_of_run
from uvsitl.offline.simulate import simulate

RUNS = 16384
SECONDS = 1.0  # simulated time of every run: the first second of the dive
SCALAR_RUNS = 4
REPEATS = 3  # both sides: the best wall and the best CPU time of this many
TARGET_RATE = 1e7
TARGET_SPEEDUP = 100.0


def cpu_s() -> float:
    """CPU seconds of this process (all its threads) and of its finished children."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def best_of(fn: Callable[[], object]) -> tuple[object, float, float]:
    """fn's result, and its best wall and best CPU seconds over REPEATS calls."""
    walls, cpus = [], []
    for _ in range(REPEATS):
        wall, cpu = time.perf_counter(), cpu_s()
        result = fn()
        walls.append(time.perf_counter() - wall)
        cpus.append(cpu_s() - cpu)
    return result, min(walls), min(cpus)


def run() -> Result:
    began = time.perf_counter()
    config = load_config()
    vehicle, thrust, ctrl, power = config.vehicle(), config.thrust(), config.controller(), config.power()
    dt, tol = config["simulate"]["dt"], config["simulate"]["arrival_tolerance"]
    traj = plan(0.0, 0.0, 12.0, vehicle, thrust, config.planner())
    plants = draw_plants(0, RUNS, vehicle, 0.75, vehicle.d)
    steps = int(round(SECONDS / dt)) + 1
    workers = os.cpu_count() or 1

    fly(traj, vehicle, ctrl, thrust, power, plants, dt, 0.05, tol, workers=workers)  # warm-up
    batch, wall, cpu = best_of(lambda: fly(traj, vehicle, ctrl, thrust, power, plants, dt, SECONDS, tol,
                                           workers=workers))
    rate = RUNS * steps / wall
    wall_1 = time.perf_counter()
    fly(traj, vehicle, ctrl, thrust, power, plants, dt, SECONDS, tol, workers=1)
    rate_1 = RUNS * steps / (time.perf_counter() - wall_1)
    singles, scalar_wall, scalar_cpu = best_of(lambda: [
        simulate(traj, vehicle, ctrl, thrust, power, plant_of_run(plants, i), dt, SECONDS)
        for i in range(SCALAR_RUNS)])
    scalar_rate, scalar_cpu_rate = SCALAR_RUNS * steps / scalar_wall, SCALAR_RUNS * steps / scalar_cpu
    cpu_rate = RUNS * steps / cpu
    speedup = cpu_rate / scalar_cpu_rate
    worst = max(abs(batch.energy_j[i] - s.energy_j[-1]) / s.energy_j[-1] for i, s in enumerate(singles))
    worst = max(worst, max(abs(batch.peak_depth_error_m[i] - float(np.max(np.abs(s.z - s.z_d))))
                           for i, s in enumerate(singles)))

    details = {
        "runs": RUNS, "steps_per_run": steps, "dt_s": dt, "workers": workers, "wall_s": wall, "cpu_s": cpu,
        "vehicle_steps_per_s": rate, "vehicle_steps_per_s_one_worker": rate_1,
        "vehicle_steps_per_cpu_s": cpu_rate, "worker_scaling": rate / rate_1,
        "scalar_steps_per_s": scalar_rate, "scalar_steps_per_cpu_s": scalar_cpu_rate, "scalar_runs": SCALAR_RUNS,
        "wall_clock_speedup": rate / scalar_rate,
        "largest_disagreement_with_simulate": worst,
    }
    notes = [] if worst <= 1e-9 and math.isfinite(worst) else [f"engine and simulate() disagree by {worst:.3g}"]
    baseline = f"a loop of simulate() calls, {scalar_rate:.3g} steps/s ({scalar_cpu_rate:.3g} per CPU-second)"
    figures = [
        Figure(f"compiled vehicle-steps/s, wall clock, {workers} threads", rate, "steps/s", baseline,
               f">= {TARGET_RATE:.0e}", rate >= TARGET_RATE),
        Figure(f"compiled ({workers} threads) / loop of simulate(), wall clock", rate / scalar_rate, "x", baseline,
               f">= {TARGET_SPEEDUP:g}x", rate / scalar_rate >= TARGET_SPEEDUP),
        Figure("compiled / loop of simulate(), per CPU-second", speedup, "x", baseline, f">= {TARGET_SPEEDUP:g}x",
               speedup >= TARGET_SPEEDUP),
    ]
    return Result("montecarlo_speed", figures, details, notes, time.perf_counter() - began)
