"""Dask campaigns on this machine: 1 against 2 worker processes, and the scheduler's overhead per task, each
against the local engine (uvsitl.offline.montecarlo.fly in this process) flying the same runs in the same run.

The campaign is RUNS random plants of the 50 % case on the 2 m dive at the default 1 ms step, in chunks of
CHUNK runs (one task each). Configurations: the local engine on every core; a LocalCluster of 1 worker
with 1 and with every numba thread; one of 2 workers with cpu_count // 2 numba threads each (the default of
`--scheduler local`). Scaling efficiency is the 2-worker rate over twice the 1-worker, 1-thread rate. The
overhead per task is the wall time of TINY_TASKS chunks of one run over a few steps on 1 worker, less the
local engine's time for the same chunks, divided by their number. All outcomes must equal the local
engine's exactly. Wall-clock figures: meaningful on an otherwise idle machine (see the load average).
"""

from __future__ import annotations

import os
import time

import numpy as np

from bench.common import Figure, Result
from uvsitl.offline.campaign import Campaign, Chunk, chunks, local_engine, run_chunks
from uvsitl.config import load_config
from uvsitl.offline.dask_engine import dask_client, dask_engine

RUNS, CHUNK = 4096, 1024
TINY_TASKS = 200
TARGET_EFFICIENCY = 0.8
TARGET_OVERHEAD_S = 0.01  # per task: 1 % of a task that takes a second


def timed(todo: list[Chunk], engine) -> tuple[np.ndarray, float]:
    """The outcome rows of todo (run order) and the wall seconds the engine took."""
    began = time.perf_counter()
    flown = run_chunks(todo, engine)
    return np.concatenate([flown.rows[c.key] for c in todo]), time.perf_counter() - began


def run() -> Result:
    began = time.perf_counter()
    cores = os.cpu_count() or 1
    config = load_config(overrides=["uncertainty.a=0.5", "uncertainty.disturbance=5.0"])
    campaign = Campaign(config, 2.0, 0.0, 0)
    todo = chunks(campaign, RUNS, CHUNK)
    steps = int(round(campaign.duration_s() / config["simulate"]["dt"])) + 1
    short = Campaign(config.with_overrides(["simulate.settle_time=0.0", "simulate.dt=0.1"]), 2.0, 0.0, 0)
    tiny = chunks(short, TINY_TASKS, 1)

    run_chunks(todo[:1], local_engine(None))  # warm-up: compile or load the kernels
    local_rows, local_s = timed(todo, local_engine(None))
    _, tiny_local_s = timed(tiny, local_engine(1))
    walls: dict[str, float] = {}
    same = True
    with dask_client("local", 1) as (client, all_threads):
        for name, threads in (("1 worker x 1 thread", 1), (f"1 worker x {all_threads} threads", all_threads)):
            run_chunks(todo[:1], dask_engine(client, threads))  # warm-up of the worker
            rows, walls[name] = timed(todo, dask_engine(client, threads))
            same &= np.array_equal(rows, local_rows, equal_nan=True)
        _, tiny_dask_s = timed(tiny, dask_engine(client, 1))
    with dask_client("local", 2) as (client, threads):
        two = f"2 workers x {threads} thread{'s' if threads > 1 else ''}"
        run_chunks(chunks(campaign, 2 * CHUNK, CHUNK)[:2], dask_engine(client, threads))
        rows, walls[two] = timed(todo, dask_engine(client, threads))
        same &= np.array_equal(rows, local_rows, equal_nan=True)

    rate = {name: RUNS * steps / wall for name, wall in walls.items()}
    local_rate = RUNS * steps / local_s
    efficiency = rate[two] / (2.0 * rate["1 worker x 1 thread"])
    overhead_s = (tiny_dask_s - tiny_local_s) / TINY_TASKS
    baseline = f"local engine, {cores} threads: {local_rate:.3g} steps/s"
    figures = [
        Figure(f"Dask {two} / local engine, wall rate", rate[two] / local_rate, "x", baseline, ">= 0.9x",
               rate[two] / local_rate >= 0.9),
        Figure("scaling efficiency, 2 workers / 2 x 1 worker (1 thread)", efficiency, "", baseline,
               f">= {TARGET_EFFICIENCY:g}", efficiency >= TARGET_EFFICIENCY),
        Figure("scheduler overhead per task", overhead_s * 1e3, "ms",
               f"local engine on the same {TINY_TASKS} one-run chunks: {tiny_local_s / TINY_TASKS * 1e3:.3g} ms each",
               f"<= {TARGET_OVERHEAD_S * 1e3:g} ms", overhead_s <= TARGET_OVERHEAD_S),
    ]
    details = {
        "runs": RUNS, "chunk_runs": CHUNK, "steps_per_run": steps, "cores": cores, "local_wall_s": local_s,
        "local_vehicle_steps_per_s": local_rate, "dask_wall_s": walls, "dask_vehicle_steps_per_s": rate,
        "tiny_tasks": TINY_TASKS, "tiny_dask_wall_s": tiny_dask_s, "tiny_local_wall_s": tiny_local_s,
        "outcomes_equal_local": bool(same),
    }
    notes = [] if same else ["a Dask configuration's outcomes differ from the local engine's"]
    return Result("dask_scaling", figures, details, notes, time.perf_counter() - began)

