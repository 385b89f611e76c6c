"""`uvgcs` command line: ground-station commands against a running uvsitl (or any ArduSub)."""

from __future__ import annotations

from collections.abc import Sequence

from gcs_tools.cli.runner import run_cli
from gcs_tools.errors import GcsError

# subcommand -> module providing add_arguments(parser) and run(args, config) -> int (config is None)
COMMANDS: dict[str, str] = {
    "zenoh-echo": "gcs_tools.cli.zenoh_echo",
    "dive": "gcs_tools.cli.dive", "mission": "gcs_tools.cli.mission", "monitor": "gcs_tools.cli.monitor",
    "params": "gcs_tools.cli.params", "log": "gcs_tools.cli.log", "bridge": "gcs_tools.cli.bridge",
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `uvgcs` console script: GcsErrors are one line and exit code 2."""
    return run_cli(argv, "uvgcs", COMMANDS, GcsError, __doc__)

