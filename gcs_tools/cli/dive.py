"""Dive to a depth in GUIDED and report planned vs actual arrival, overshoot, settled error and energy.

Arms, switches to GUIDED, sets the goal, shows a progress bar while it dives, holds --settle seconds of
vehicle time, then prints the summary. Exit 0 on arrival; a refusal, timeout or lost link is one line
on stderr and exit 2. The vehicle is left armed and holding the depth: once this command's GCS heartbeats
stop, its GCS failsafe (FS_GCS_ENABLE, FS_GCS_TIMEOUT) decides what happens next.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from gcs_tools.cli.common import add_connection_arguments, connect, number
from gcs_tools.client.flight import fly_guided, start_recording
from gcs_tools.client.metrics import StepResult
from gcs_tools.client.mission_file import DEFAULT_TOLERANCE_M, MissionStep


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("depth", metavar="DEPTH", help="goal depth in m (positive down)")
    add_connection_arguments(p)
    p.add_argument("--timeout", default="120", metavar="S", help="wall seconds to wait for arrival (default 120)")
    p.add_argument("--tolerance", default=str(DEFAULT_TOLERANCE_M), metavar="M",
                   help=f"how close counts as arrived, m (default {DEFAULT_TOLERANCE_M})")
    p.add_argument("--settle", default="5", metavar="S",
                   help="vehicle seconds to hold after arrival before measuring the error (default 5)")
    p.add_argument("--plot", metavar="FILE", help="write a depth/velocity/thrust plot (PNG)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON (progress goes to stderr)")


def summary_lines(result: StepResult, settle_s: float) -> list[str]:
    """The human-readable dive summary."""
    def fmt(value: float | None, unit: str, digits: int) -> str:
        return "-" if value is None or math.isnan(value) else f"{value:.{digits}f} {unit}"

    return [
        f"dive to {result.goal_m:g} m: {'arrived' if result.reached else 'NOT arrived'}",
        f"  planned arrival  {fmt(result.planned_s, 's after the goal', 2)}",
        f"  actual arrival   {fmt(result.travel_s, 's after the goal', 2)}"
        f" (within {result.tolerance_m:g} m from then on)",
        f"  overshoot        {fmt(result.overshoot_m, 'm', 3)}",
        f"  settled error    {fmt(result.error_m, 'm', 3)} ({settle_s:g} s after arrival)",
        f"  energy used      {fmt(result.energy_j, 'J', 0)}",
    ]


def run(args: argparse.Namespace, config: None) -> int:
    goal = number(args.depth, "DEPTH", minimum=0.0)
    timeout = number(args.timeout, "--timeout", minimum=0.0, strict=True)
    tolerance = number(args.tolerance, "--tolerance", minimum=0.0, strict=True)
    settle = number(args.settle, "--settle", minimum=0.0)
    progress_stream = sys.stderr if args.json else sys.stdout
    with connect(args) as vehicle:
        series = start_recording(vehicle)
        step = MissionStep(depth_m=goal, hold_s=settle, tolerance_m=tolerance)
        (result,) = fly_guided(vehicle, series, [step], timeout, progress_stream)  # one step, one result
    if args.plot:
        from gcs_tools.logs.plots import plot_dive  # matplotlib only when plotting: CLI startup

        plot_dive(series, args.plot, f"uvgcs dive {goal:g} m")
    if args.json:
        print(json.dumps({**result.to_dict(), "plot": args.plot}, allow_nan=False))
    else:
        print("\n".join(summary_lines(result, settle)))
        if args.plot:
            print(f"plot: {args.plot}")
    return 0 if result.reached else 1

