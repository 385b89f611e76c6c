"""List, read or change the vehicle's parameters (PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET).

`set` prints the value the vehicle echoes; a refused value is one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse

from gcs_tools.cli.common import add_connection_arguments, connect, number
from gcs_tools.errors import GcsError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("action", choices=("list", "get", "set"), help="list every parameter, get one, or set one")
    p.add_argument("name", nargs="?", metavar="NAME", help="parameter name (get, set)")
    p.add_argument("value", nargs="?", metavar="VALUE", help="new value (set)")
    add_connection_arguments(p)


def format_value(value: float) -> str:
    """A parameter value as ground stations show it: integers without a decimal point."""
    return str(int(value)) if float(value).is_integer() else f"{value:.7g}"


def run(args: argparse.Namespace, config: None) -> int:
    needs = {"list": (False, False), "get": (True, False), "set": (True, True)}[args.action]
    if needs != (args.name is not None, args.value is not None):
        usage = {"list": "params list", "get": "params get NAME", "set": "params set NAME VALUE"}[args.action]
        raise GcsError(f"usage: uvgcs {usage}")
    value = number(args.value, "VALUE") if args.action == "set" else None
    name = args.name.upper() if args.name else None
    with connect(args) as vehicle:
        if args.action == "list":
            params = vehicle.list_params()
            width = max((len(n) for n in params), default=0)
            for n in sorted(params):
                print(f"{n:<{width}}  {format_value(params[n])}")
        elif args.action == "get":
            print(f"{name} {format_value(vehicle.get_param(name))}")
        else:
            print(f"{name} {format_value(vehicle.set_param(name, value))}")
    return 0
