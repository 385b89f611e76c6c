"""Fly a dive offline in closed loop (planner + SMC + plant, or ArduSub's depth controller + plant) and report the
paper's figures."""

from __future__ import annotations

import argparse

from uvsitl.cli.options import add_dive_arguments, add_step_argument, dive_config, finite_float, print_json
from uvsitl.config import Config
from uvsitl.config_rules import CONTROLLERS
from uvsitl.offline.simulate import simulate_dive


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_dive_arguments(p, uncertainty=True)
    add_step_argument(p)
    p.add_argument("--controller", choices=CONTROLLERS,
                   help="override controller.kind: smc (the EET tracked by the SMC) or ardusub (ArduSub's depth "
                        "controller in GUIDED, the psc section's gains)")
    p.add_argument("--duration", type=finite_float, metavar="S", help="simulated time (s), default arrival + settle")
    p.add_argument("--out", metavar="CSV", help="write the time series (t, z, v, a, z_d, v_d, a_d, U, s, energy_j)")
    p.add_argument("--plot", metavar="PNG", help="write the Fig. 4-7 style plot")


def run(args: argparse.Namespace, config: Config) -> int:
    config = dive_config(args, config)
    if args.controller:
        config = config.with_overrides([f"controller.kind={args.controller}"], option=f"--controller {args.controller}")
    result = simulate_dive(config, args.target, args.start, args.velocity, args.duration)
    summary = result.summary(config["simulate"]["arrival_tolerance"])
    summary["plan"] = result.trajectory.plan
    if args.out:
        result.write_csv(args.out)
    if args.plot:
        from uvsitl.offline.plots import plot_run

        plot_run(result, args.plot)
    if args.json:
        print_json(summary)
        return 0
    err = summary["max_abs_error"]
    who = "SMC" if result.controller == "smc" else "ArduSub's depth controller, against"
    print(f"{who} plan {summary['plan']}: planned arrival {summary['planned_arrival_s']:.3f} s, "
          f"arrived (within {config['simulate']['arrival_tolerance']:g} m) at {summary['arrival_time_s']:.3f} s, "
          f"final depth {summary['final_depth_m']:.4f} m")
    print(f"max |error|: depth {err['depth_m'] * 1e3:.2f} mm, velocity {err['velocity_mps'] * 1e3:.2f} mm/s, "
          f"acceleration {err['accel_mps2'] * 1e3:.1f} mm/s^2")
    print(f"thrust {summary['thrust_min_n']:.2f} .. {summary['thrust_max_n']:.2f} N, energy {summary['energy_j']:.0f} J")
    for label, path in (("csv", args.out), ("plot", args.plot)):
        if path:
            print(f"{label}: {path}")
    return 0
