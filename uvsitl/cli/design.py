"""Size a vehicle: energy-optimal cruise thrust and boost, worst-case arrival and acceleration, SMC thrust envelope,
and Table 1's bounds checked against the plant it will fly (a table; WARNING when a bound is too small)."""

from __future__ import annotations

import argparse
import sys

from uvsitl.cli.options import finite_float, print_json
from uvsitl.config import Config


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--target", type=finite_float, required=True, metavar="Z", help="goal depth (m)")
    p.add_argument("--start", type=finite_float, default=0.0, metavar="Z0", help="start depth (m)")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of text")


def run(args: argparse.Namespace, config: Config) -> int:
    # scipy.optimize: loaded only by the command that needs it
    from firmware_sim.control.design import PlantMismatch, design_report, sag_thrust_factor
    from uvsitl.world.waves import significant_heave_force_n, wave_components

    u, e = config["uncertainty"], config["environment"]
    sea = wave_components(e["wave_height_m"], e["wave_period_s"], e["wave_gamma"], e["wave_components"],
                          e["wave_seed"])
    hold_m = min(args.target, e["bottom_depth"])  # where the SMC holds: the goal, or the floor above it
    sag = 1.0 if config["thrusters"]["ideal"] else sag_thrust_factor(config["energy"]["curve"],
                                                                      config["autopilot"]["battery_cells"])
    mismatch = PlantMismatch(u["a"], config["payload"]["weight"], u["disturbance"], e["current_n"],
                             significant_heave_force_n(sea, hold_m, config.vehicle().A), sag)
    r = design_report(args.start, args.target, config.vehicle(), config.thrust(), config.controller(),
                      config.planner(), config.power(), mismatch)
    for c in r["bound_checks"]:
        if not c["covered"]:
            print(f"WARNING: {c['bound']} = {c['value']:g} {c['unit']} is smaller than the {c['mismatch']:.2f} "
                  f"{c['unit']} of {c['source']}: the SMC's design does not cover this plant", file=sys.stderr)
    if args.json:
        print_json(r)
        return 0
    print(f"energy-optimal cruise: U2 = {r['optimal_U2_n']:.2f} N at {r['optimal_cruise_speed_mps']:.3f} m/s, "
          f"{r['optimal_energy_per_m_j']:.1f} J/m (configured U2 {r['configured_U2_n']:g} N: "
          f"{r['configured_energy_per_m_j']:.1f} J/m)")
    if args.target > args.start:
        print(f"energy-optimal boost for this dive at that U2 (planner eet-boost, with --set thrust.U2="
              f"{r['optimal_U2_n']:.2f}): U3 = {r['optimal_boost_thrust_n']:.2f} N, fraction "
              f"{r['optimal_boost_fraction']:.3f}: {r['optimal_boost_energy_j']:.1f} J "
              f"(EET without boost {r['optimal_u2_eet_energy_j']:.1f} J)")
    else:
        print("no boost for an ascent: eet-boost floats up with the thrusters off, as the EET does")
    print(f"arrival: nominal {r['nominal_arrival_s']:.2f} s, worst case over the uncertainty box "
          f"{r['worst_case_arrival_s']:.2f} s")
    print(f"peak acceleration: nominal {r['nominal_peak_accel_mps2']:.3f} m/s^2, worst case "
          f"{r['worst_case_peak_accel_mps2']:.3f} m/s^2")
    verdict = "within" if r["within_thrust_bounds"] else "OUTSIDE"
    print(f"SMC thrust along the plan (Eqs. 44, 46): {r['smc_thrust_min_n']:.2f} .. {r['smc_thrust_max_n']:.2f} N, "
          f"{verdict} the thrust bounds")
    print("SMC bounds (Table 1) against the mismatch with the plant:")
    print(f"  {'bound':5} {'value':>9} {'mismatch':>9}  {'unit':5} {'verdict':9} source")
    for c in r["bound_checks"]:
        print(f"  {c['bound']:5} {c['value']:9.2f} {c['mismatch']:9.2f}  {c['unit']:5} "
              f"{'ok' if c['covered'] else 'TOO SMALL':9} {c['source']}")
    return 0
