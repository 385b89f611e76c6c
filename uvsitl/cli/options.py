"""Options several subcommands share, each turned into a config override so validation stays in one place."""

from __future__ import annotations

import argparse
import json
import math
import sys

from firmware_sim.model import PLANNERS
from uvsitl.config import Config, ConfigError
from uvsitl.config_rules import RULES


def finite_float(text: str) -> float:
    """argparse type: a finite float (NaN and inf are refused with a one-line error)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
    return value


def add_dive_arguments(p: argparse.ArgumentParser, uncertainty: bool = False) -> None:
    """--target, --start, --velocity, --planner (and --uncertainty) as the plan/simulate commands take them."""
    p.add_argument("--target", type=finite_float, required=True, metavar="Z", help="goal depth (m, positive down)")
    p.add_argument("--start", type=finite_float, default=0.0, metavar="Z0", help="start depth (m), default 0")
    p.add_argument("--velocity", type=finite_float, default=0.0, metavar="V0",
                   help="start vertical velocity (m/s, positive down), default 0")
    p.add_argument("--planner", choices=PLANNERS, help="override planner.kind")
    if uncertainty:
        p.add_argument("--uncertainty", type=finite_float, metavar="a",
                       help="plant uncertainty amplitude of Eqs. 48-49 (e.g. 0.2, 0.75); also turns on the "
                            "Eq. 51 disturbance D = d sin(2t + pi) unless uncertainty.disturbance is set")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of text")


def add_step_argument(p: argparse.ArgumentParser) -> None:
    """--dt, the closed-loop simulations' fixed step (dive_config applies it)."""
    p.add_argument("--dt", type=finite_float, metavar="S", help="fixed step (s), overrides simulate.dt")


def dive_config(args: argparse.Namespace, config: Config) -> Config:
    """The configuration with the dive options (--planner, --dt, --uncertainty) applied as overrides; errors
    name the option."""
    if args.planner:
        config = config.with_overrides([f"planner.kind={args.planner}"], option=f"--planner {args.planner}")
    dt = getattr(args, "dt", None)
    if dt is not None:
        config = config.with_overrides([f"simulate.dt={dt!r}"], option=f"--dt {dt:g}")
    overrides = []
    a = getattr(args, "uncertainty", None)
    if a is not None:
        check, meaning = RULES[("uncertainty", "a")]
        if not check(a):
            raise ConfigError(f"--uncertainty must be {meaning}, got {a!r}")
        overrides.append(f"uncertainty.a={a!r}")
        if config["uncertainty"]["disturbance"] == 0.0:
            overrides.append(f"uncertainty.disturbance={config['vehicle']['d']!r}")
    return config.with_overrides(overrides)


def print_json(obj: object) -> None:
    """One JSON document on stdout (NaN written as null, as JSON has no NaN)."""
    def clean(x: object) -> object:
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x

    json.dump(clean(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")
