"""Subcommand command lines with one error convention: what `uvgcs` and `uvsitl` share.

A subcommand is a module with add_arguments(parser) and run(args, config) -> int. An error the user caused
(an instance of the command line's error base) is one line on stderr and exit code 2; Ctrl-C exits 130; a
closed stdout (`uvsitl plan --json | head`) ends quietly, as Unix filters do. It lives in gcs_tools, the
lower layer, so the ground station needs nothing of the simulator and the simulator's CLI imports it.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any


def build_parser(prog: str, commands: dict[str, str], description: str | None = None,
                 common: Callable[[argparse.ArgumentParser], None] | None = None) -> argparse.ArgumentParser:
    """The argument parser with every subcommand (name -> module), each given common(parser)'s options first."""
    parser = argparse.ArgumentParser(prog=prog, description=description, allow_abbrev=False)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name in commands.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.__doc__.splitlines()[0], description=module.__doc__,
                           allow_abbrev=False)  # `--signing-key HEX` must not pass for --signing-key-file
        if common is not None:
            common(p)
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def run_cli(argv: Sequence[str] | None, prog: str, commands: dict[str, str],
            errors: type[Exception] | tuple[type[Exception], ...], description: str | None = None,
            common: Callable[[argparse.ArgumentParser], None] | None = None,
            configure: Callable[[argparse.Namespace], Any] | None = None) -> int:
    """Parse argv, make the subcommand's config with configure(args) (None without) and run the subcommand.

    errors are the user's mistakes and the vehicle's refusals: one line `prog: error: ...`, exit code 2.
    """
    try:  # a Ctrl-C while the subcommands are imported (~0.5 s) ends quietly too
        args = build_parser(prog, commands, description, common).parse_args(argv)
        config = configure(args) if configure is not None else None
        return int(args._module.run(args, config) or 0)
    except errors as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
