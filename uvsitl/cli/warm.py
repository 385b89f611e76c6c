"""Compile the numerical core once, into the cache (NUMBA_CACHE_DIR): an image build or a CI job's first step.

Loads every kernel `uvsitl run` (paced and --speedup max, with either depth controller), `simulate`,
`montecarlo` and `physics` (for a vehicle with an ArduSub frame's count of vertical thrusters) call, with the
argument types they call them with, a line for each as it is done; a later start loads them and compiles
nothing. Run again, it only loads them (a few seconds). On two or more CPUs the Monte Carlo's lanes, about 40 %
of a first run's compile and sharing little with the rest (their callees are copied into them), compile in a
second process beside the others; the cache's index is saved under a lock (firmware_sim.jit), so the two may
save signatures of one kernel at once. docs/sitl.md, Starting fast, says how a CI pipeline keeps the cache.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor

from uvsitl.config import Config

APART = "uvsitl montecarlo, sweep"  # the step compiled in a process of its own when there is a second CPU


def add_arguments(p: argparse.ArgumentParser) -> None:
    """No options of its own."""


def run(args: argparse.Namespace, config: Config) -> int:
    from firmware_sim.jit import cache_root

    print(f"uvsitl warm: compiling the numerical core into {cache_root()}", flush=True)
    began = time.perf_counter()
    labels = [label for label, _ in steps(config)]
    if (os.cpu_count() or 1) > 1:
        with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
            apart: Future = pool.submit(load, config, [APART])
            load(config, [label for label in labels if label != APART])
            apart.result()
    else:
        load(config, labels)
    print(f"uvsitl warm: done in {time.perf_counter() - began:.1f} s", flush=True)
    return 0


def load(config: Config, labels: list[str]) -> None:
    """The steps named, in this process, a line as each is done (a first compile announced once for them all)."""
    from firmware_sim.jit import announcing

    with announcing():
        for label, call in steps(config):
            if label in labels:
                started = time.perf_counter()
                call()
                print(f"uvsitl warm: {label}: {time.perf_counter() - started:.1f} s", flush=True)


def steps(config: Config) -> list[tuple[str, Callable[[], object]]]:
    """What each command compiles, as (what, a call that loads it): the calls those commands make, on a
    throwaway vehicle or a dive of a few steps, so the kernels get the commands' own signatures."""
    from firmware_sim.errors import UvsitlError
    from uvsitl.offline.campaign import Campaign, Chunk, fly_chunk
    from uvsitl.offline.simulate import simulate_dive
    from uvsitl.physics.ardupilot_json import frame_for
    from uvsitl.physics.server import warm_up as physics_warm_up
    from uvsitl.sitl.warm_up import warm_up
    from uvsitl.world.build import plant_from_config, sensors_from_config

    firmware = config.firmware(1)
    sensor = sensors_from_config(config, config["sitl"]["autopilot_hz"])[0].model
    plant = plant_from_config(config, ideal_thrusters=config["thrusters"]["ideal"])  # as uvsitl.sitl.vehicle's
    campaign = Campaign(config, 1.0, 0.0, 0)
    ardusub = config.with_overrides(["controller.kind=ardusub"]).firmware(1)
    try:
        frame = frame_for(None, config["energy"]["thrusters"])
        physics = [("uvsitl physics", lambda: physics_warm_up(plant_from_config(config, ideal_thrusters=False),
                                                              frame, config["sitl"]["physics_hz"]))]
    except UvsitlError:  # no ArduSub frame has the vehicle's count of vertical thrusters: no physics to serve
        physics = []
    return [("uvsitl run (paced)", lambda: warm_up(firmware, sensor, plant)),
            ("uvsitl run --speedup max (compiled spans)", lambda: warm_up(firmware, sensor, plant, spans=True)),
            ("uvsitl run, ArduSub's depth controller", lambda: warm_up(ardusub, sensor, plant, spans=True)),
            ("uvsitl simulate, compare", lambda: simulate_dive(config, 1.0, duration_s=0.01)),
            ("uvsitl montecarlo, sweep", lambda: fly_chunk(Chunk(campaign, 0, 2, ""), 1)), *physics]
