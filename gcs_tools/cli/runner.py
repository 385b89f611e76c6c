"""Subcommand command lines with one error convention: what `uvgcs` and `uvsitl` share.

A subcommand is a module with add_arguments(parser) and run(args, config) -> int. An error the user caused
(an instance of the command line's error base) is one line on stderr and exit code 2; Ctrl-C exits 130; a
closed stdout (`uvsitl plan --json | head`) ends quietly, as Unix filters do. It lives in gcs_tools, the
lower layer, so the ground station needs nothing of the simulator and the simulator's CLI imports it.
"""

from __future__ import annotations

import argparse
import ast
import gc
import importlib
import importlib.util
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any


def build_parser(prog: str, commands: dict[str, str], description: str | None = None,
                 common: Callable[[argparse.ArgumentParser], None] | None = None,
                 chosen: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with every subcommand (name -> module), each given common(parser)'s options first.

    Only the chosen subcommand's module is imported and its options added: a command pays for its own imports
    alone; the others are names that take no options of their own. With none chosen (top-level help, a
    mistyped command) their one-line helps are read from the modules' docstrings without running them, so
    `--help` lists every command at the cost of reading a few files."""
    parser = argparse.ArgumentParser(prog=prog, description=description, allow_abbrev=False)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name in commands.items():
        if name != chosen:
            sub.add_parser(name, help=None if chosen else _docstring(module_name).splitlines()[0], add_help=False)
            continue
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.__doc__.splitlines()[0], description=module.__doc__,
                           allow_abbrev=False)  # `--signing-key HEX` must not pass for --signing-key-file
        if common is not None:
            common(p)
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def _docstring(module_name: str) -> str:
    """A module's docstring, read from its source without running it (imported when it ships without source)."""
    spec = importlib.util.find_spec(module_name)
    if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
        return importlib.import_module(module_name).__doc__ or ""
    return ast.get_docstring(ast.parse(Path(spec.origin).read_bytes()), clean=False) or ""


def parse(prog: str, commands: dict[str, str], argv: list[str], description: str | None = None,
          common: Callable[[argparse.ArgumentParser], None] | None = None) -> argparse.Namespace:
    """argv parsed by the parser of the subcommand it names (its first word; else the one argparse finds after
    the top-level options, which print the help or an error and exit unless only `--` comes first)."""
    if argv and argv[0] in commands:
        return build_parser(prog, commands, description, common, argv[0]).parse_args(argv)
    found, _ = build_parser(prog, commands, description, common).parse_known_args(argv)
    return build_parser(prog, commands, description, common, found.command).parse_args(argv)


def run_cli(argv: Sequence[str] | None, prog: str, commands: dict[str, str],
            errors: type[Exception] | tuple[type[Exception], ...], description: str | None = None,
            common: Callable[[argparse.ArgumentParser], None] | None = None,
            configure: Callable[[argparse.Namespace], Any] | None = None) -> int:
    """Parse argv, make the subcommand's config with configure(args) (None without) and run the subcommand.

    errors are the user's mistakes and the vehicle's refusals: one line `prog: error: ...`, exit code 2.

    With argv None the process is this command's, and the garbage collector keeps out of its start and exit,
    whose objects (modules; numba's compiler once a kernel loads) live as long as the process: it is off while the
    subcommand imports, and what each step left alive is frozen (gc.freeze) after it, so neither the command's
    collections nor the interpreter's last ones at exit scan it (~0.14 s of a warm `uvsitl simulate`'s ~0.7 s went
    to those last ones). A command closes its own files; none is left to that exit. A caller passing argv (a
    test, a script) keeps its collector as it was.
    """
    whole_process = argv is None
    try:  # a Ctrl-C while the subcommand is imported ends quietly too
        if whole_process:
            gc.disable()
        try:
            args = parse(prog, commands, sys.argv[1:] if argv is None else list(argv), description, common)
        finally:
            _freeze(whole_process)
        config = configure(args) if configure is not None else None
        try:
            return int(args._module.run(args, config) or 0)
        finally:
            _freeze(whole_process)
    except errors as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


def _freeze(whole_process: bool) -> None:
    """In a process that is one command's, every object alive moved out of the collector's scans, and the
    collector on (it was off while the subcommand imported)."""
    if whole_process:
        gc.freeze()
        gc.enable()
