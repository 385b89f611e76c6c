"""Finished chunks on disk (`--out DIR`), so a campaign run again resumes and recomputes nothing.

One .npy file a chunk, DIR/chunks/<key>.npy, the key naming everything its outcomes depend on (the
configuration, dive, seed and code through the campaign digest, then the run range): a changed
configuration has other keys and never reuses old files. A file is written under a temporary name and
renamed, so a campaign killed mid-write leaves no half chunk; one that does not read back as the chunk's
array (wrong shape, damaged) is flown again.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from uvsitl.offline.campaign import Chunk
from uvsitl.offline.simulate import OUTCOMES


class ChunkStore:
    """The chunks kept under root/chunks."""

    def __init__(self, root: str | Path) -> None:
        self.dir = Path(root) / "chunks"

    def path(self, chunk: Chunk) -> Path:
        return self.dir / f"{chunk.key}.npy"

    def load(self, chunk: Chunk) -> np.ndarray | None:
        """The chunk's kept outcome rows, or None when it has none (or an unreadable one)."""
        try:
            rows = np.load(self.path(chunk), allow_pickle=False)
        except (OSError, ValueError):
            return None
        return rows if rows.shape == (chunk.runs, len(OUTCOMES)) and rows.dtype == np.float64 else None

    def save(self, chunk: Chunk, rows: np.ndarray) -> None:
        """Keep the chunk's outcome rows (atomically: a temporary file renamed into place)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        path = self.path(chunk)
        temporary = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npy")
        np.save(temporary, rows, allow_pickle=False)
        os.replace(temporary, path)
