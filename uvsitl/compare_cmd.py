"""Compare the EET with the time-optimal baseline on one dive: arrival time and energy, and a plot."""

from __future__ import annotations

import argparse

from firmware_sim.planner import plan
from uvsitl.cli_options import finite_float, print_json
from uvsitl.config import Config
from uvsitl.simulate import SimResult, simulate_dive


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--target", type=finite_float, required=True, metavar="Z", help="goal depth (m)")
    p.add_argument("--start", type=finite_float, default=0.0, metavar="Z0", help="start depth (m)")
    p.add_argument("--plot", metavar="PNG", default="out/compare.png", help="plot file (default out/compare.png)")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of a table")


def run(args: argparse.Namespace, config: Config) -> int:
    configs = {kind: config.with_overrides([f"planner.kind={kind}"]) for kind in ("eet", "time-optimal")}
    longest = max(plan(args.start, 0.0, args.target, c.vehicle(), c.thrust(), c.planner()).duration
                  for c in configs.values()) + config["simulate"]["settle_time"]
    results: dict[str, SimResult] = {k: simulate_dive(c, args.target, args.start, duration_s=longest)
                                     for k, c in configs.items()}
    tol = config["simulate"]["arrival_tolerance"]
    rows = {}
    for kind, r in results.items():
        arrival = r.trajectory.t_end
        rows[kind] = {"planned_arrival_s": arrival, "arrival_time_s": r.arrival_time(tol),
                      "energy_to_arrival_j": float(r.energy_j[r.t <= arrival][-1]),
                      "thrust_max_n": float(r.thrust.max()), "thrust_min_n": float(r.thrust.min())}
    from uvsitl.plots import plot_compare

    plot_compare(results, args.plot)
    if args.json:
        print_json({"target_m": args.target, "planners": rows, "plot": args.plot})
        return 0
    print(f"{'planner':<14}{'arrival s':>10}{'energy J':>10}{'thrust N':>18}")
    for kind, row in rows.items():
        print(f"{kind:<14}{row['planned_arrival_s']:>10.2f}{row['energy_to_arrival_j']:>10.0f}"
              f"{row['thrust_min_n']:>9.1f}..{row['thrust_max_n']:<7.1f}")
    eet, fast = rows["eet"], rows["time-optimal"]
    print(f"EET takes {eet['planned_arrival_s'] / fast['planned_arrival_s']:.2f}x the time for "
          f"{eet['energy_to_arrival_j'] / fast['energy_to_arrival_j']:.2f}x the energy; plot: {args.plot}")
    return 0
