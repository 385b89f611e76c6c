"""Compare the planners on one dive: arrival time, energy and thrust range of each, time and energy against the
first planner, and a plot."""

from __future__ import annotations

import argparse
import sys

from firmware_sim.model import PLANNERS
from firmware_sim.control.planner import plan
from uvsitl.cli.options import finite_float, print_json
from firmware_sim.errors import UvsitlError
from uvsitl.config import Config, ConfigError
from uvsitl.offline.simulate import SimResult, simulate_dive


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--target", type=finite_float, required=True, metavar="Z", help="goal depth (m)")
    p.add_argument("--start", type=finite_float, default=0.0, metavar="Z0", help="start depth (m)")
    p.add_argument("--planners", nargs="+", choices=PLANNERS, metavar="KIND",
                   help=f"planners to fly ({', '.join(PLANNERS)}); default every one the configuration allows, "
                        "the first being the reference of the ratios")
    p.add_argument("--plot", metavar="PNG", default="out/compare.png", help="plot file (default out/compare.png)")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of a table")


def planner_configs(config: Config, kinds: list[str] | None) -> tuple[dict[str, Config], dict[str, str]]:
    """The configuration of each planner and, when no list was given, why a planner was left out (eet-boost
    needs a U2 below its boost); a planner the user named that the configuration refuses is a ConfigError."""
    configs, skipped = {}, {}
    for kind in kinds or PLANNERS:
        try:
            configs[kind] = config.with_overrides([f"planner.kind={kind}"], option=f"--planners {kind}")
        except ConfigError as exc:
            if kinds:
                raise
            skipped[kind] = exc.reason
    return configs, skipped


def run(args: argparse.Namespace, config: Config) -> int:
    if args.target == args.start:
        raise UvsitlError(f"compare: --target {args.target:g} is the start depth: there is no dive to compare")
    configs, skipped = planner_configs(config, args.planners)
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
    reference_kind = next(iter(rows))
    reference = rows[reference_kind]
    for row in rows.values():
        row["time_ratio"] = row["planned_arrival_s"] / reference["planned_arrival_s"]
        row["energy_ratio"] = row["energy_to_arrival_j"] / reference["energy_to_arrival_j"]
    from uvsitl.offline.plots import plot_compare

    plot_compare(results, args.plot)
    if args.json:
        print_json({"target_m": args.target, "reference": reference_kind, "planners": rows, "skipped": skipped,
                    "plot": args.plot})
        return 0
    print(f"{'planner':<14}{'arrival s':>10}{'energy J':>10}{'thrust N':>18}{'time x':>8}{'energy x':>10}")
    for kind, row in rows.items():
        print(f"{kind:<14}{row['planned_arrival_s']:>10.2f}{row['energy_to_arrival_j']:>10.0f}"
              f"{row['thrust_min_n']:>9.1f}..{row['thrust_max_n']:<7.1f}{row['time_ratio']:>8.2f}"
              f"{row['energy_ratio']:>10.2f}")
    print(f"ratios against {reference_kind}; plot: {args.plot}")
    for kind, why in skipped.items():
        print(f"uvsitl: {kind} left out: {why}", file=sys.stderr)
    return 0
