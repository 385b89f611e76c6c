"""A Monte-Carlo campaign cut into chunks: what determines a chunk's outcomes, its key, and flying it.

A campaign is a validated configuration, a dive (start and target depth), a seed and whether the thrusters are
ideal. A run's plant is the configured one (uvsitl.world.build.plant_from_config: the vehicle, the environment's
current, seafloor and waves, ideal thrusters or the T200s and battery) with the run's draws of Eqs. 48-51 on top
(uvsitl.offline.montecarlo.draw_plants) and its own sea: the wave phases seeded with (environment.wave_seed, seed, run
index), so the sea differs run to run. The controller sees the true state (no sensor model), as in
uvsitl.offline.simulate. Its runs are cut into chunks of consecutive run indices, and since a run's plant depends on
(campaign, run index) alone, a chunk's outcomes are a function of (campaign, first, stop): any engine,
in any order, on any machine, gives the same arrays, and a chunk kept under its key never needs flying again.
Which engine flies the chunks is the caller's choice (this process, or Dask: uvsitl.offline.dask_engine).
"""

from __future__ import annotations

import functools

import hashlib
import json
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

import firmware_sim.control.planner
import uvsitl.offline.montecarlo
import uvsitl.world.build
from firmware_sim.control.planner import plan
from firmware_sim.control.trajectory import Trajectory
from uvsitl.config import Config
from uvsitl.offline.montecarlo import Outcomes, draw_plants, fly_batch, fly_rows, psc_rows
from uvsitl.world.plant import PLANT, WAVES
from uvsitl.offline.simulate import OUTCOME, fly_psc
from uvsitl.world.build import plant_from_config
from uvsitl.world.waves import wave_components

CHUNK_RUNS = 10 * 1024  # runs per chunk, about 1e4: one Dask task, one compiled batch, one stored file


def uncertainty_bound(config: Config) -> float:
    """The bound a on the A and C amplitudes of Eqs. 48-49 a campaign draws within: uncertainty.a or, when that
    is 0, the controller's design bound max(dA/A, dC/C) (0.2 in Table 1)."""
    vehicle = config.vehicle()
    return config["uncertainty"]["a"] or max(vehicle.dA / vehicle.A, vehicle.dC / vehicle.C)


def code_digest() -> str:
    """A hash of the source that turns a chunk's inputs into its outcomes: the kernels, the planner, the building
    of the plant from the configuration, this file."""
    files = sorted(fly_batch.source_files() | fly_psc.source_files() | {
        firmware_sim.control.planner.__file__, uvsitl.world.build.__file__, uvsitl.offline.montecarlo.__file__,
        __file__})
    return hashlib.sha256(b"".join(Path(f).read_bytes() for f in files)).hexdigest()


@dataclass(frozen=True)
class Campaign:
    """Everything a run's outcomes depend on besides its index: the configuration (uncertainty bounds, step,
    controller, planner, thrust, energy model, environment), the dive from start_m to target_m (m, positive
    down), the seed, and ideal_thrusters: True flies the commanded thrust clipped to the thrusters' limits (the
    paper's plant, and the Monte Carlo's default), False the `thrusters` and `battery` sections' T200s."""

    config: Config
    target_m: float
    start_m: float
    seed: int
    ideal_thrusters: bool = True

    def trajectory(self) -> Trajectory:
        """The planned dive every run flies (planned once per campaign)."""
        return self._planned

    @functools.cached_property
    def _planned(self) -> Trajectory:
        c = self.config
        return plan(self.start_m, 0.0, self.target_m, c.vehicle(), c.thrust(), c.planner())

    def duration_s(self) -> float:
        """Simulated time of each run: the planned dive plus simulate.settle_time."""
        return self.trajectory().duration + self.config["simulate"]["settle_time"]

    def digest(self, code: str) -> str:
        """16 hex digits naming this campaign's chunks; code is code_digest(), so changed kernels change it."""
        text = json.dumps({"config": self.config.data, "target_m": self.target_m, "start_m": self.start_m,
                           "seed": self.seed, "outcomes": OUTCOME.names, "code": code}
                          | ({} if self.ideal_thrusters else {"thrusters": "t200"}), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def plants(self, first: int, stop: int) -> np.ndarray:
        """The plant rows of runs first .. stop - 1: the configured plant, each run's Eqs. 48-51 draws and sea."""
        c = self.config
        unc, env = c["uncertainty"], c["environment"]
        base = plant_from_config(c, self.ideal_thrusters)
        drawn = draw_plants(self.seed, stop - first, c.vehicle(), unc["a"], unc["disturbance"],
                            unc["disturbance_omega"], first=first)
        rows = np.tile(base.row, (stop - first, 1))
        columns = [PLANT.a, PLANT.a_c, PLANT.wobble_phase, PLANT.disturbance_n, PLANT.phase, PLANT.omega]
        rows[:, columns] = drawn[:, columns]
        for i in range(stop - first):
            sea = wave_components(env["wave_height_m"], env["wave_period_s"], env["wave_gamma"],
                                  env["wave_components"], (env["wave_seed"], self.seed, first + i))
            rows[i, WAVES:] = sea.ravel()
        return rows


@dataclass(frozen=True)
class Chunk:
    """Runs first .. stop - 1 of a campaign; key names it (campaign digest and the run range)."""

    campaign: Campaign
    first: int
    stop: int
    key: str

    @property
    def runs(self) -> int:
        return self.stop - self.first


def chunks(campaign: Campaign, runs: int, chunk_runs: int = CHUNK_RUNS, code: str | None = None) -> list[Chunk]:
    """The campaign's first `runs` runs in chunks of chunk_runs (the last may be shorter)."""
    digest = campaign.digest(code_digest() if code is None else code)
    return [Chunk(campaign, first, min(first + chunk_runs, runs), f"{digest}-{first}-{min(first + chunk_runs, runs)}")
            for first in range(0, runs, chunk_runs)]


def fly_chunk(chunk: Chunk, threads: int | None = None,
              progress: Callable[[float], None] | None = None) -> np.ndarray:
    """The chunk's outcomes, (runs, OUTCOME.size), flown by the compiled batch on `threads` of numba's threads
    (None: all, capped by NUMBA_NUM_THREADS), or with controller.kind ardusub by ArduSub's controller run by run,
    progress told the fraction done; a pure function of the chunk, so it may run anywhere, twice."""
    c, traj, sim = chunk.campaign.config, chunk.campaign.trajectory(), chunk.campaign.config["simulate"]
    plants = chunk.campaign.plants(chunk.first, chunk.stop)
    if c["controller"]["kind"] == "ardusub":
        return psc_rows(traj, c.psc(), c.psc_limits(), c.thrust(), c.power(), plants, sim["dt"],
                        chunk.campaign.duration_s(), sim["arrival_tolerance"], progress, c.ardusub_depth())
    return fly_rows(traj, c.vehicle(), c.controller(), c.thrust(), c.power(), plants, sim["dt"],
                    chunk.campaign.duration_s(), sim["arrival_tolerance"], progress, threads)


# An engine takes the chunks to fly and yields each with its outcomes as it finishes, in any order.
Engine = Callable[[list[Chunk]], Iterable[tuple[Chunk, np.ndarray]]]


def local_engine(threads: int | None = None) -> Engine:
    """Fly the chunks one after another in this process, each on `threads` of numba's threads."""
    def fly_all(todo: list[Chunk]) -> Iterator[tuple[Chunk, np.ndarray]]:
        for chunk in todo:
            yield chunk, fly_chunk(chunk, threads)

    return fly_all


class Store(Protocol):
    """Where finished chunks are kept (uvsitl.offline.chunk_store.ChunkStore)."""

    def load(self, chunk: Chunk) -> np.ndarray | None: ...

    def save(self, chunk: Chunk, rows: np.ndarray) -> None: ...


@dataclass(frozen=True)
class Flown:
    """What run_chunks did: the outcome rows by chunk key, and how many runs were flown and how many found kept."""

    rows: dict[str, np.ndarray]
    flown_runs: int
    kept_runs: int

    def outcomes(self, todo: list[Chunk]) -> Outcomes:
        """The outcomes of these chunks' runs, in run order."""
        return Outcomes.from_array(np.concatenate([self.rows[c.key] for c in todo]))


def run_chunks(todo: list[Chunk], engine: Engine, store: Store | None = None,
               progress: Callable[[float], None] | None = None) -> Flown:
    """Fly every chunk not already in store (each distinct key once), saving each as it finishes; progress gets
    the fraction of runs done (0..1) after each chunk."""
    distinct = list({c.key: c for c in todo}.values())
    rows = {c.key: kept for c in distinct if store is not None and (kept := store.load(c)) is not None}
    kept_runs = sum(c.runs for c in distinct if c.key in rows)
    total, done = sum(c.runs for c in distinct), kept_runs
    if progress is not None:
        progress(done / total)
    for chunk, out in engine([c for c in distinct if c.key not in rows]):
        if store is not None:
            store.save(chunk, out)
        rows[chunk.key] = out
        done += chunk.runs
        if progress is not None:
            progress(done / total)
    return Flown(rows, total - kept_runs, kept_runs)


def steps_per_run(campaign: Campaign) -> int:
    """Vehicle steps each run of the campaign takes (for a vehicle-steps/s figure)."""
    return int(round(campaign.duration_s() / campaign.config["simulate"]["dt"])) + 1

