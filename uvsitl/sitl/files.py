"""Files the SITL writes: the location checked at start (not at the first write), the content replaced atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from firmware_sim.errors import UvsitlError


def check_writable(path: str | Path, option: str) -> None:
    """UvsitlError naming option unless path can be a file in an existing, writable directory."""
    if Path(path).is_dir():
        raise UvsitlError(f"{option} {path}: is a directory")
    directory = Path(path).resolve().parent
    if not directory.is_dir():
        raise UvsitlError(f"{option} {path}: directory {directory} does not exist")
    if not os.access(directory, os.W_OK):
        raise UvsitlError(f"{option} {path}: directory {directory} is not writable")


def write_atomically(path: str | Path, text: str) -> None:
    """Replace path with text (a temporary file in the same directory, synced, then renamed), so a crash
    mid-write leaves the previous file; raises OSError when the directory is not writable."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
