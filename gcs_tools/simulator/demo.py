"""`make run`: start a SITL faster than real time, fly config/missions/demo.yaml in AUTO over real UDP,
print the result table, write out/demo.png, and stop the SITL (also on Ctrl-C or an error)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from importlib import resources

from gcs_tools.client.flight import fly_mission
from gcs_tools.client.metrics import format_table
from gcs_tools.client.mission_file import load_mission, parse_mission
from gcs_tools.client.vehicle import Vehicle
from gcs_tools.errors import GcsError
from gcs_tools.logs.plots import plot_dive
from gcs_tools.simulator.launcher import SitlProcess


def demo_steps(path: str | None):
    """The mission to fly: path, or the shipped missions/demo.yaml."""
    if path:
        return load_mission(path)
    shipped = resources.files("uvsitl.defaults") / "missions" / "demo.yaml"
    return parse_mission(shipped.read_text(encoding="utf-8"), "missions/demo.yaml")


def progress(line: str) -> None:
    """A line of the SITL's start a person waits through (its first run's compile), on stderr."""
    print(line, file=sys.stderr, flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gcs_tools.simulator.demo", description=__doc__)
    p.add_argument("--mission", metavar="FILE", help="mission file (default: the shipped missions/demo.yaml)")
    p.add_argument("--mode", choices=("auto", "guided"), default="auto")
    p.add_argument("--speedup", type=float, default=10.0, help="SITL speedup (default 10)")
    p.add_argument("--plot", default="out/demo.png", metavar="FILE", help="plot file (default out/demo.png)")
    args = p.parse_args(argv)
    try:
        steps = demo_steps(args.mission)
        with SitlProcess(speedup=args.speedup, on_compile=progress) as sitl:  # a fresh machine's compile, said
            print(f"uvsitl run started (pid {sitl.pid}, {sitl.ready['mavlink']}, speedup {args.speedup:g})", flush=True)
            with Vehicle(sitl.mavlink_url) as vehicle:
                results, series = fly_mission(vehicle, steps, args.mode, 120.0, sys.stdout)
        plot = plot_dive(series, args.plot, f"uvsitl demo ({args.mode}, speedup {args.speedup:g})")
        print(format_table(results))
        print(f"plot: {plot}")
        return 0 if all(r.reached for r in results) else 1
    except GcsError as exc:
        print(f"demo: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("demo: interrupted; SITL stopped", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
