"""Plan a dive with the closed-form EET (or the time-optimal baseline) and print its segments."""

from __future__ import annotations

import argparse

from firmware_sim.control.energy import plan_energy_j
from firmware_sim.control.planner import plan
from uvsitl.cli.options import add_dive_arguments, dive_config, print_json
from uvsitl.config import Config


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_dive_arguments(p)


def run(args: argparse.Namespace, config: Config) -> int:
    config = dive_config(args, config)
    traj = plan(args.start, args.velocity, args.target, config.vehicle(), config.thrust(), config.planner())
    report = traj.to_dict()
    report["energy_j"] = plan_energy_j(traj, config.power())
    if args.json:
        print_json(report)
        return 0
    print(f"{traj.planner} plan {traj.plan}: {args.start:g} m -> {args.target:g} m, arrival {traj.t_end:.3f} s, "
          f"t1 {traj.t1:.3f} s, t2 {traj.t2:.3f} s, v_max {traj.v_max:.3f} m/s, v_m {traj.v_m:.3f} m/s, "
          f"z_e* {traj.z_e_star:.3f} m, energy {report['energy_j']:.0f} J")
    print(f"{'segment':<11}{'t start s':>10}{'t end s':>10}{'z start m':>11}{'z end m':>10}{'v start':>9}"
          f"{'v end':>8}{'thrust N':>10}")
    for s in traj.segments:
        print(f"{s.kind:<11}{s.t_start:>10.3f}{s.t_end:>10.3f}{s.z_start:>11.3f}{s.z_end:>10.3f}"
              f"{s.v_start:>9.3f}{s.v_end:>8.3f}{s.thrust_n:>10.2f}")
    return 0
