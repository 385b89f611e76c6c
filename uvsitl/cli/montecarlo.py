"""Fly many dives at once, each with its own random plant (Eqs. 48-51), and report the spread.

Every run flies the same plan with the same controller, which sees the true state (no sensor model); the
plant is the configured one (--vehicle, --environment: current, seafloor, waves with a sea of its own each run;
ideal thrusters, or the T200s with --thrusters t200) whose A and C amplitudes are drawn separately within the
bound a, with random phases and a random disturbance amplitude within [0, d].
Any run can be replayed with `uvsitl simulate` semantics (uvsitl.offline.montecarlo.plant_of_run). With
--scheduler the runs go as chunks of about 1e4 to Dask (uvsitl.offline.dask_engine), and with --out DIR each
finished chunk is kept so the same command resumes; a run's draw depends on the seed and its index alone,
so every engine gives the same outcomes, run for run.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

import numpy as np

from firmware_sim.vehicle.params import PLANNERS
from uvsitl.offline.campaign import (CHUNK_RUNS, Campaign, Chunk, Engine, Flown, chunks, fly_chunk, local_engine, run_chunks,
                             steps_per_run, uncertainty_bound)
from uvsitl.offline.chunk_store import ChunkStore
from uvsitl.cli.options import add_step_argument, dive_config, finite_float, print_json
from uvsitl.config import Config
from uvsitl.offline.montecarlo import METRICS, SUMMARY_METRICS, Outcomes, summarise

UNITS = {"arrival_time_s": "s", "peak_depth_error_m": "m", "peak_thrust_n": "N", "energy_j": "J", "overshoot_m": "m",
         "hold_error_m": "m", "hold_rms_m": "m", "arrival_over_plan": "-"}
THRUSTERS = ("ideal", "t200")


def label(name: str) -> str:
    """A figure's name without its unit's suffix (arrival_time_s: arrival_time)."""
    return name.removesuffix("_" + UNITS[name].lower())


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


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_campaign_arguments(p)
    p.add_argument("--plot", metavar="PNG", help="write histograms of the six figures")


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


def run(args: argparse.Namespace, config: Config) -> int:
    config = campaign_config(args, config)
    sim, unc = config["simulate"], config["uncertainty"]
    campaign = Campaign(config, args.target, args.start, args.seed, args.thrusters == "ideal")
    traj, duration, steps = campaign.trajectory(), campaign.duration_s(), steps_per_run(campaign)
    began = time.perf_counter()
    campaign_report: dict = {}
    if args.scheduler is None and args.out is None:
        outcomes = fly_here(args, campaign)
        flown_runs = args.runs
    else:
        todo = chunks(campaign, args.runs, args.chunk_runs)
        flown = fly_campaign(args, todo)
        outcomes, flown_runs = flown.outcomes(todo), flown.flown_runs
        campaign_report = {"scheduler": args.scheduler or "in-process", "chunks": len(todo),
                           "kept_runs": flown.kept_runs}
    elapsed = time.perf_counter() - began
    report = {
        "runs": args.runs, "seed": args.seed, "target_m": args.target, "start_m": args.start,
        "uncertainty": unc["a"], "disturbance_n": unc["disturbance"], "dt_s": sim["dt"], "duration_s": duration,
        "thrusters": args.thrusters, "plan": traj.plan, "planned_arrival_s": traj.t_end,
        "arrival_tolerance_m": sim["arrival_tolerance"], **summarise(outcomes, traj.t_end),
        **campaign_report, "wall_s": elapsed, "vehicle_steps_per_s": flown_runs * steps / elapsed,
    }
    if args.plot:
        plot_histograms(outcomes, args.plot, f"{args.runs} dives to {args.target:g} m, a = {unc['a']:g}, "
                                             f"d = {unc['disturbance']:g} N, seed {args.seed}")
    if args.json:
        print_json(report)
        return 0
    print(f"{args.runs} dives {args.start:g} -> {args.target:g} m (plan {traj.plan}, planned arrival "
          f"{traj.t_end:.3f} s), a = {unc['a']:g}, d = {unc['disturbance']:g} N, seed {args.seed}, "
          f"{args.thrusters} thrusters")
    print(f"{'':22}{'p5':>12}{'p50':>12}{'p95':>12}{'max':>12}")
    for name in (*SUMMARY_METRICS, "arrival_over_plan"):
        cells = "".join(f"{'-' if x is None else f'{x:.6g}':>12}" for x in report[name].values())
        print(f"{label(name) + ' (' + UNITS[name] + ')':22}{cells}")
    print(f"within thrust bounds: {report['within_thrust_bounds']:.1%} of runs; never arrived: {report['not_arrived']}")
    print(f"{report['vehicle_steps_per_s']:.3g} vehicle-steps/s ({elapsed:.2f} s)"
          + (f"; {campaign_report['kept_runs']} runs found in {args.out}" if args.out else ""))
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def fly_here(args: argparse.Namespace, campaign: Campaign) -> Outcomes:
    """The local engine as it always was: every run as one chunk, flown on --workers threads behind a bar."""
    with progress_bar() as bar:
        return Outcomes.from_array(fly_chunk(Chunk(campaign, 0, args.runs, ""), args.workers, bar))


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


def plot_histograms(outcomes: Outcomes, path: str, title: str) -> None:
    """Histograms of every METRICS figure: arrival time, peak depth error, peak thrust, energy, overshoot and
    hold error (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(14, 7))
    for ax, name in zip(axes.flat, METRICS, strict=True):
        values = getattr(outcomes, name)
        ax.hist(values[np.isfinite(values)], bins=40, color="tab:blue", alpha=0.8)
        ax.set_xlabel(f"{label(name).replace('_', ' ')} ({UNITS[name]})")
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{title}; within thrust bounds {np.mean(~outcomes.saturated):.1%}")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
