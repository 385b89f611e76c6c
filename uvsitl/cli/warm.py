"""Compile the numerical core once, into the cache (NUMBA_CACHE_DIR): an image build or a CI job's first step.

Loads every kernel `uvsitl run` (paced and --speedup max, with either depth controller), `simulate`,
`montecarlo` and `physics` (for a vehicle with an ArduSub frame's count of vertical thrusters) call, with the
argument types they call them with, a line for each as it is done; a later start loads them and compiles
nothing. Run again, it only loads them (a few seconds). docs/sitl.md, Starting fast, says how a CI pipeline
keeps the cache.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

from uvsitl.config import Config


def add_arguments(p: argparse.ArgumentParser) -> None:
    """No options of its own."""


def run(args: argparse.Namespace, config: Config) -> int:
    from firmware_sim.jit import announcing, cache_root

    print(f"uvsitl warm: compiling the numerical core into {cache_root()}", flush=True)
    began = time.perf_counter()
    with announcing():
        for label, load in steps(config):
            started = time.perf_counter()
            load()
            print(f"uvsitl warm: {label}: {time.perf_counter() - started:.1f} s", flush=True)
    print(f"uvsitl warm: done in {time.perf_counter() - began:.1f} s", flush=True)
    return 0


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
