"""List the shipped vehicle and environment presets (--vehicle NAME, --environment NAME), one line each."""

from __future__ import annotations

import argparse

from uvsitl.config import PRESET_KINDS, Config, presets


def add_arguments(p: argparse.ArgumentParser) -> None:
    """No options of its own."""


def run(args: argparse.Namespace, config: Config) -> int:
    for kind in PRESET_KINDS:
        print(f"--{kind}:")
        for name, description in presets(kind).items():
            print(f"  {name:16} {description}")
    return 0
