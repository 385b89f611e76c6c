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
import time

import numpy as np

from uvsitl.cli.campaign import add_campaign_arguments, campaign_config, fly_campaign, progress_bar
from uvsitl.cli.options import print_json
from uvsitl.config import Config
from uvsitl.offline.campaign import Campaign, Chunk, chunks, fly_chunk, steps_per_run
from uvsitl.offline.montecarlo import METRICS, SUMMARY_METRICS, Outcomes, summarise

UNITS = {"arrival_time_s": "s", "peak_depth_error_m": "m", "peak_thrust_n": "N", "energy_j": "J", "overshoot_m": "m",
         "hold_error_m": "m", "hold_rms_m": "m", "arrival_over_plan": "-"}


def label(name: str) -> str:
    """A figure's name without its unit's suffix (arrival_time_s: arrival_time)."""
    return name.removesuffix("_" + UNITS[name].lower())


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_campaign_arguments(p)
    p.add_argument("--plot", metavar="PNG", help="write histograms of the six figures")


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
