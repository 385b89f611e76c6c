"""uvsitl: software-in-the-loop simulator of an underwater vehicle's depth axis (EET planner, SMC, ArduSub over MAVLink, Zenoh)."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from firmware_sim.errors import UvsitlError

# subcommand -> module providing add_arguments(parser) and run(args, config) -> int
COMMANDS: dict[str, str] = {
    "plan": "uvsitl.plan_cmd",
    "simulate": "uvsitl.simulate_cmd",
    "compare": "uvsitl.compare_cmd",
    "design": "uvsitl.design_cmd",
    "montecarlo": "uvsitl.montecarlo_cmd",
    "run": "uvsitl.run_cmd",
}


def build_parser(prog: str = "uvsitl", commands: dict[str, str] = COMMANDS, with_config: bool = True,
                 description: str | None = __doc__) -> argparse.ArgumentParser:
    """The argument parser with every subcommand and, with_config, the shared --config/--set."""
    parser = argparse.ArgumentParser(prog=prog, description=description, allow_abbrev=False)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name in commands.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.__doc__.splitlines()[0], description=module.__doc__,
                           allow_abbrev=False)  # `--signing-key HEX` must not pass for --signing-key-file
        if with_config:
            p.add_argument("--config", metavar="FILE", help="YAML file overriding the shipped defaults")
            p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                           help="override one configuration value (repeatable)")
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def run_cli(argv: Sequence[str] | None, prog: str, commands: dict[str, str], with_config: bool = True,
            description: str | None = __doc__) -> int:
    """Parse argv, load the configuration (with_config) and run the subcommand.

    Project errors (UvsitlError) become one line on stderr and exit code 2; Ctrl-C exits 130; a
    closed stdout (`uvsitl plan --json | head`) ends quietly, as Unix filters do.
    """
    try:  # a Ctrl-C while the subcommands are imported (~0.5 s) ends quietly too
        from uvsitl.config import load_config

        args = build_parser(prog, commands, with_config, description).parse_args(argv)
        config = load_config(args.config, args.overrides) if with_config else None
        return int(args._module.run(args, config) or 0)
    except UvsitlError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `uvsitl` console script."""
    return run_cli(argv, "uvsitl", COMMANDS)


if __name__ == "__main__":
    sys.exit(main())
