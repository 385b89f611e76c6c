"""Print the Foxglove layout of a dive (Figs. 4-7 and the state table) as JSON: `uvsitl foxglove-layout > layout.json`.

Import it in Foxglove (Layouts > Import from file), then open `uvsitl run --foxglove` live or an MCAP file.
"""

from __future__ import annotations

import argparse

from gcs_tools.logs.foxglove_layout import layout_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    """No options of its own."""


def run(args: argparse.Namespace, config: object) -> int:
    print(layout_json())
    return 0
