"""What the montecarlo and sweep commands share: a campaign's options, its configuration, the engine of --scheduler
that flies its chunks, and the progress bar on a terminal."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

from firmware_sim.model import PLANNERS
from uvsitl.cli.options import add_step_argument, dive_config, finite_float
from uvsitl.config import Config
from uvsitl.offline.campaign import CHUNK_RUNS, Chunk, Engine, Flown, local_engine, run_chunks, uncertainty_bound
from uvsitl.offline.chunk_store import ChunkStore

THRUSTERS = ("ideal", "t200")


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def add_campaign_arguments(p: argparse.ArgumentParser) -> None:
    """The options of a Monte Carlo campaign, `uvsitl montecarlo`'s and `uvsitl sweep`'s."""
    p.add_argument("--target", type=finite_float, required=True, metavar="Z", help="goal depth (m, positive down)")
    p.add_argument("--start", type=finite_float, default=0.0, metavar="Z0", help="start depth (m), default 0")
    p.add_argument("--planner", choices=PLANNERS, help="override planner.kind")
    p.add_argument("--runs", type=positive_int, required=True, metavar="N", help="number of dives")
    p.add_argument("--uncertainty", type=finite_float, metavar="a",
                   help="bound on the A and C amplitudes of Eqs. 48-49, default uncertainty.a or, when that is 0, "
                        "the controller's design bound max(dA/A, dC/C) (0.2 in Table 1); the disturbance amplitude "
                        "bound is uncertainty.disturbance or, when that is 0, vehicle.d")
    add_step_argument(p)
    p.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default 0): same seed, same runs")
    p.add_argument("--thrusters", choices=THRUSTERS, default="ideal",
                   help="ideal (default, the paper's plant): the command clipped to the thrusters' limits; t200: the "
                        "`thrusters` and `battery` sections' T200s (dead band, spin-up, voltage sag)")
    p.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1, metavar="W",
                   help="threads sharing the runs, or with --scheduler local the Dask worker processes (default: "
                        "the number of CPUs)")
    p.add_argument("--scheduler", metavar="local|tcp://HOST:PORT",
                   help="fly chunks of runs as Dask tasks: on a LocalCluster of --workers processes, or on the "
                        "cluster of the scheduler at that address (default: in this process)")
    p.add_argument("--chunk-runs", type=positive_int, default=CHUNK_RUNS, metavar="N",
                   help=f"runs per chunk, one Dask task and one kept file (default {CHUNK_RUNS})")
    p.add_argument("--out", metavar="DIR", help="keep each finished chunk in DIR/chunks: the same command run "
                                                "again resumes and flies only what is missing")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of text")


def campaign_config(args: argparse.Namespace, config: Config) -> Config:
    """The configuration with the dive options applied and the uncertainty bound resolved (see --uncertainty)."""
    if args.uncertainty is None:
        args.uncertainty = uncertainty_bound(config)
    return dive_config(args, config)


@contextmanager
def engine_for(args: argparse.Namespace) -> Iterator[Engine]:
    """The engine --scheduler asks for: this process on --workers threads, or Dask (started and stopped here)."""
    if args.scheduler is None:
        yield local_engine(args.workers)
        return
    from uvsitl.offline.dask_engine import dask_client, dask_engine

    with dask_client(args.scheduler, args.workers) as (client, threads):
        yield dask_engine(client, threads)


def fly_campaign(args: argparse.Namespace, todo: list[Chunk]) -> Flown:
    """Fly the chunks on the engine of --scheduler, keeping them in --out (each kept file not used, and each chunk
    not kept, told on stderr), behind a progress bar on a terminal."""
    store = ChunkStore(args.out, report).open() if args.out else None
    with engine_for(args) as engine, progress_bar() as bar:
        return run_chunks(todo, engine, store, bar)


def report(line: str) -> None:
    """One line on stderr, as `uvsitl: line`."""
    print(f"uvsitl: {line}", file=sys.stderr, flush=True)


@contextmanager
def progress_bar() -> Iterator[ProgressBar | None]:
    """A ProgressBar on stderr when it is a terminal (None on a pipe: nothing is drawn), closed at the end."""
    bar = ProgressBar(sys.stderr) if sys.stderr.isatty() else None
    yield bar
    if bar is not None:
        bar.close()


class ProgressBar:
    """A one-line progress bar on a terminal stream, redrawn at most every 0.1 s."""

    def __init__(self, stream: TextIO, width: int = 40) -> None:
        self.stream, self.width, self.last = stream, width, 0.0

    def __call__(self, fraction: float) -> None:
        now = time.monotonic()
        if now - self.last < 0.1 and fraction < 1.0:
            return
        self.last = now
        filled = int(round(self.width * fraction))
        self.stream.write(f"\r[{'#' * filled}{'.' * (self.width - filled)}] {fraction:6.1%}")
        self.stream.flush()

    def close(self) -> None:
        self(1.0)
        self.stream.write("\n")
        self.stream.flush()
