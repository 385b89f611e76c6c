"""uvsitl: software-in-the-loop simulator of an underwater vehicle's depth axis (EET planner, SMC, ArduSub over MAVLink, Zenoh)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from firmware_sim.errors import UvsitlError
from gcs_tools.cli.runner import run_cli

if TYPE_CHECKING:
    from uvsitl.config import Config

# subcommand -> module providing add_arguments(parser) and run(args, config) -> int
COMMANDS: dict[str, str] = {
    "plan": "uvsitl.cli.plan",
    "simulate": "uvsitl.cli.simulate",
    "compare": "uvsitl.cli.compare",
    "design": "uvsitl.cli.design",
    "montecarlo": "uvsitl.cli.montecarlo",
    "sweep": "uvsitl.cli.sweep",
    "run": "uvsitl.cli.run",
    "physics": "uvsitl.cli.physics",
    "fleet": "uvsitl.cli.fleet",
    "foxglove-layout": "uvsitl.cli.foxglove_layout",
    "presets": "uvsitl.cli.presets",
    "warm": "uvsitl.cli.warm",
}


def add_config_arguments(p: argparse.ArgumentParser) -> None:
    """The --vehicle/--environment presets and --config/--set every subcommand takes (applied in that order)."""
    p.add_argument("--vehicle", metavar="NAME", help="vehicle preset (config/vehicles/NAME.yaml; `uvsitl presets`)")
    p.add_argument("--environment", metavar="NAME",
                   help="environment preset (config/environments/NAME.yaml; `uvsitl presets`)")
    p.add_argument("--config", metavar="FILE", help="YAML file overriding the shipped defaults")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one configuration value (repeatable)")


def configure(args: argparse.Namespace) -> Config:
    """The shipped configuration with the presets, --config and --set applied (ConfigError, a UvsitlError, if bad).

    Imported here, inside run_cli's guard, so a Ctrl-C while the config loader imports ends quietly too."""
    from uvsitl.config import load_config

    return load_config(args.config, args.overrides, args.vehicle, args.environment)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `uvsitl` console script: errors are one line and exit code 2 (gcs_tools.cli.runner)."""
    return run_cli(argv, "uvsitl", COMMANDS, UvsitlError, __doc__, add_config_arguments, configure)


if __name__ == "__main__":
    sys.exit(main())
