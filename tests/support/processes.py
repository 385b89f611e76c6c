"""Commands run as a user runs them: this environment's Python in a fresh process, its output kept as text."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


def python(*args: object, timeout_s: float = 120.0, env: dict[str, str] | None = None,
           cwd: str | Path | None = None) -> subprocess.CompletedProcess:
    """`python ARGS` on this interpreter in a new process, waited for up to timeout_s (wall s); env adds to (or
    overrides) this process's environment."""
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, timeout=timeout_s,
                          cwd=cwd, env=None if env is None else {**os.environ, **env})


def uvsitl(*args: object, **kwargs) -> subprocess.CompletedProcess:
    """`uvsitl ARGS` (python -m uvsitl.cli), run as python() runs it."""
    return python("-m", "uvsitl.cli", *args, **kwargs)


def uvgcs(*args: object, **kwargs) -> subprocess.CompletedProcess:
    """`uvgcs ARGS` (python -m gcs_tools.cli), run as python() runs it."""
    return python("-m", "gcs_tools.cli", *args, **kwargs)
