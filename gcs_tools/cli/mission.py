"""Fly a YAML dive mission (steps: depth, hold, tolerance, surface) and print a per-step result table.

--mode auto uploads it as a MAVLink mission (NAV_WAYPOINT items) and runs it with MISSION_START;
--mode guided sends the depth goals one by one in GUIDED. Either way: a progress bar per step, a
table (or --json) and, with --plot, a PNG. The vehicle is disarmed at the end. Exit 0 when every step
arrived, 1 when some did not, 2 on a bad file, a refusal, a timeout or a lost link (after the table and
plot of the steps flown until then).
"""

from __future__ import annotations

import argparse
import json
import sys

from gcs_tools.cli.common import add_connection_arguments, connect, number
from gcs_tools.client.flight import FLY, MissionAborted, fly_mission
from gcs_tools.client.metrics import StepResult, format_table
from gcs_tools.client.mission_file import load_mission
from gcs_tools.client.telemetry import TelemetrySeries


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE.yaml", help="mission file (see config/missions/)")
    p.add_argument("--mode", choices=sorted(FLY), default="auto",
                   help="auto: upload and run a MAVLink mission; guided: one depth goal at a time (default auto)")
    add_connection_arguments(p)
    p.add_argument("--timeout", default="120", metavar="S", help="wall seconds allowed per step (default 120)")
    p.add_argument("--plot", metavar="FILE", help="write a depth/velocity/thrust plot (PNG)")
    p.add_argument("--json", action="store_true", help="print the results as JSON (progress goes to stderr)")


def report(results: list[StepResult], mode: str, plot: str | None, as_json: bool) -> None:
    """Print the result table (or JSON)."""
    if as_json:
        print(json.dumps({"mode": mode, "steps": [r.to_dict() for r in results], "plot": plot}, allow_nan=False))
        return
    print(format_table(results))
    if plot:
        print(f"plot: {plot}")


def write_plot(series: TelemetrySeries, args: argparse.Namespace) -> None:
    from gcs_tools.logs.plots import plot_dive  # matplotlib only when plotting: CLI startup

    plot_dive(series, args.plot, f"uvgcs mission {args.file} ({args.mode})")


def run(args: argparse.Namespace, config: None) -> int:
    steps = load_mission(args.file)
    timeout = number(args.timeout, "--timeout", minimum=0.0, strict=True)
    with connect(args) as vehicle:
        try:
            results, series = fly_mission(vehicle, steps, args.mode, timeout,
                                          sys.stderr if args.json else sys.stdout)
        except MissionAborted as aborted:  # what was flown is still worth a table and a plot
            if aborted.results:
                if args.plot:
                    write_plot(aborted.series, args)
                report(aborted.results, args.mode, args.plot, args.json)
            raise
    if args.plot:
        write_plot(series, args)
    report(results, args.mode, args.plot, args.json)
    return 0 if all(r.reached for r in results) else 1
