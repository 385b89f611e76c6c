"""Compare the planners on one dive: arrival time, energy and thrust range of each, time and energy against the
first planner, and a plot; or, with --controllers, the controllers (the EET + SMC, ArduSub's depth controller) on the
same dive and plant: arrival, overshoot, energy, hold RMS and time at the thrust bounds, and a plot."""

from __future__ import annotations

import argparse
import sys

from firmware_sim.model import PLANNERS
from firmware_sim.control.planner import plan
from uvsitl.cli.options import finite_float, print_json
from firmware_sim.errors import UvsitlError
from uvsitl.config import Config, ConfigError
from uvsitl.config_rules import CONTROLLERS
from uvsitl.offline.simulate import SimResult, simulate_dive


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--target", type=finite_float, required=True, metavar="Z", help="goal depth (m)")
    p.add_argument("--start", type=finite_float, default=0.0, metavar="Z0", help="start depth (m)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--planners", nargs="+", choices=PLANNERS, metavar="KIND",
                       help=f"planners to fly ({', '.join(PLANNERS)}); default every one the configuration allows, "
                            "the first being the reference of the ratios")
    which.add_argument("--controllers", type=controller_list, metavar="KIND,KIND",
                       help=f"controllers to fly instead ({', '.join(CONTROLLERS)}), comma-separated, each on the "
                            "configured planner's dive")
    p.add_argument("--hold", type=finite_float, default=20.0, metavar="S",
                   help="--controllers: seconds flown after the longest planned arrival + settle time, the hold "
                        "whose RMS is reported (default 20)")
    p.add_argument("--plot", metavar="PNG", default="out/compare.png", help="plot file (default out/compare.png)")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of a table")


def controller_list(text: str) -> list[str]:
    """argparse type: a comma-separated list of distinct controller kinds."""
    kinds = [k.strip() for k in text.split(",")]
    bad = [k for k in kinds if k not in CONTROLLERS]
    if bad or len(set(kinds)) != len(kinds):
        raise argparse.ArgumentTypeError(f"{text!r}: expected distinct kinds of {', '.join(CONTROLLERS)}, "
                                         "comma-separated")
    return kinds


def compare_controllers(args: argparse.Namespace, config: Config) -> int:
    """Each controller of --controllers on the configured dive, the same plant and duration: their figures
    (SimResult.dive_figures, the hold the last --hold seconds) as a table or JSON, and the plot."""
    if not args.hold > 0.0:
        raise UvsitlError(f"compare: --hold {args.hold:g} must be > 0 s")
    configs = {k: config.with_overrides([f"controller.kind={k}"]) for k in args.controllers}
    duration = plan(args.start, 0.0, args.target, config.vehicle(), config.thrust(), config.planner()).duration \
        + config["simulate"]["settle_time"] + args.hold
    results = {k: simulate_dive(c, args.target, args.start, duration_s=duration) for k, c in configs.items()}
    thrust, tol = config.thrust(), config["simulate"]["arrival_tolerance"]
    rows = {k: r.dive_figures(tol, duration - args.hold, thrust.min_n, thrust.max_n) for k, r in results.items()}
    from uvsitl.offline.plots import plot_compare

    plot_compare(results, args.plot)
    if args.json:
        print_json({"target_m": args.target, "arrival_tolerance_m": tol, "hold_from_s": duration - args.hold,
                    "controllers": rows, "plot": args.plot})
        return 0
    print(f"{'controller':<11}{'arrival s':>10}{'x plan':>8}{'overshoot m':>13}{'energy J':>10}{'to arrival J':>14}"
          f"{'hold RMS mm':>13}{'at bounds s':>13}")
    for kind, row in rows.items():
        print(f"{kind:<11}{row['arrival_time_s']:>10.2f}{row['arrival_over_plan']:>8.2f}{row['overshoot_m']:>13.3f}"
              f"{row['energy_j']:>10.0f}{row['energy_to_arrival_j']:>14.0f}{1e3 * row['hold_rms_m']:>13.3f}"
              f"{row['at_bounds_s']:>13.2f}")
    print(f"arrival within {tol:g} m, hold the last {args.hold:g} s; plot: {args.plot}")
    return 0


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
    if args.controllers:
        return compare_controllers(args, config)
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
