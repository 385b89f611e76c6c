"""Finished chunks on disk (`--out DIR`), so a campaign run again resumes and recomputes nothing.

One file a chunk, DIR/chunks/<key>.npz, the key naming everything its outcomes depend on (the
configuration, dive, seed and code through the campaign digest, then the run range): a changed
configuration has other keys and never reuses old files. The file is numpy's archive (a zip whose members
carry CRC-32s) of the chunk's outcome rows and its key, so it says whose rows it holds: a resume uses it only
when it reads back whole, as this chunk's key and rows of this chunk's shape; a file that is torn, damaged,
not a chunk, or another chunk's (copied or swapped in) is flown again, and each is told in one line. A file is
written under a temporary name and renamed, so a campaign killed mid-write leaves no half chunk.
"""

from __future__ import annotations

import os
import struct
import tempfile
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.lib.npyio import NpzFile

from firmware_sim.errors import UvsitlError
from uvsitl.offline.campaign import Chunk
from uvsitl.offline.simulate import OUTCOME

ROWS, KEY = "rows", "key"  # the archive's members

# what numpy's loader and the zip and deflate readers beneath it raise on a file that is not a whole archive of
# arrays: its OS, format and CRC errors, a member that is missing, compressed in a way zipfile cannot read, or
# encrypted (RuntimeError), and a damaged header's shape asking for more memory than there is
UNREADABLE = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error,
              NotImplementedError, RuntimeError, MemoryError, OverflowError, struct.error)


class ChunkStoreError(UvsitlError):
    """A --out directory where chunks cannot be kept."""


def read_chunk(path: Path, chunk: Chunk) -> np.ndarray | str:
    """The chunk's outcome rows kept at path, or why the file there cannot be used as them."""
    if path.is_dir():
        return "is a directory, not a chunk file"
    try:
        loaded = np.load(path, allow_pickle=False)
        if not isinstance(loaded, NpzFile):  # a bare .npy array
            return "is not a chunk archive"
        with loaded as archive:
            key, rows = archive[KEY], archive[ROWS]
    except UNREADABLE as exc:
        return f"is torn or damaged ({type(exc).__name__}: {exc})" if str(exc) else f"is torn or damaged ({exc!r})"
    if key.shape != () or key.dtype.kind != "U" or str(key) != chunk.key:
        return f"holds another chunk ({str(key)[:60] if key.dtype.kind == 'U' else 'no key'})"
    if rows.shape != (chunk.runs, OUTCOME.size) or rows.dtype != np.float64:
        return f"holds {rows.shape} {rows.dtype} rows, not ({chunk.runs}, {OUTCOME.size}) float64"
    return rows


class ChunkStore:
    """The chunks kept under root/chunks; report is told one line for each kept file that is not used, and for
    each chunk that cannot be kept (the campaign goes on: its outcomes are in memory)."""

    def __init__(self, root: str | Path, report: Callable[[str], None]) -> None:
        self.dir = Path(root) / "chunks"
        self.report = report
        self.rejected = 0  # kept files not used: flown again

    def open(self) -> ChunkStore:
        """Make the directory and check a file can be written there (ChunkStoreError, one line, if not)."""
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=self.dir):
                pass
        except OSError as exc:
            raise ChunkStoreError(f"--out: cannot keep chunks in {self.dir}: {exc.strerror or exc}") from None
        return self

    def path(self, chunk: Chunk) -> Path:
        return self.dir / f"{chunk.key}.npz"

    def load(self, chunk: Chunk) -> np.ndarray | None:
        """The chunk's kept outcome rows, or None when it has none (reported when a file there is not usable)."""
        path = self.path(chunk)
        if not path.exists():
            return None
        rows = read_chunk(path, chunk)
        if isinstance(rows, str):
            self.rejected += 1
            self.report(f"{path} {rows}: flown again")
            return None
        return rows

    def save(self, chunk: Chunk, rows: np.ndarray) -> None:
        """Keep the chunk's outcome rows (atomically: a temporary file renamed into place); one that cannot be
        kept (a directory in its place, a full disk) is reported."""
        path = self.path(chunk)
        temporary = path.with_name(f".{path.stem}.{os.getpid()}.tmp")
        try:
            with open(temporary, "wb") as f:
                np.savez(f, **{ROWS: rows, KEY: np.array(chunk.key)})
            os.replace(temporary, path)
        except OSError as exc:
            temporary.unlink(missing_ok=True)
            self.report(f"{path}: cannot keep the chunk ({exc.strerror or exc}); the next run flies it again")
