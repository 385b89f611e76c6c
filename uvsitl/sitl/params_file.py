"""Parameters and the mission kept across restarts in --params-file (the SITL's EEPROM).

The file is JSON written atomically (a temporary file in the same directory, then rename), so a
crash mid-write leaves the previous file. A file that is not ours or not readable is never
overwritten: it is moved aside to FILE.bad (FILE.bad.1, ... if taken) with a clear message, and the
defaults are used.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from uvsitl.sitl.files import write_atomically

FORMAT = "uvsitl-params"
VERSION = 1


@dataclass(frozen=True)
class Stored:
    """What a params file holds: parameters set by a ground station, by name, and the mission items."""

    params: dict[str, float] = field(default_factory=dict)
    mission: list[dict] = field(default_factory=list)


@dataclass(frozen=True)
class LoadResult:
    """The stored state; a message for the operator when the file had to be set aside; may_save False
    when a bad file could not be moved aside (it must not be overwritten)."""

    stored: Stored
    message: str | None = None
    may_save: bool = True


def decode(text: str) -> Stored:
    """Parse a params file's text; raises ValueError saying what is wrong."""
    data = json.loads(text)
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"not a uvsitl parameters file (no \"format\": \"{FORMAT}\")")
    if data.get("version") != VERSION:
        raise ValueError(f"version {data.get('version')!r}, this uvsitl reads version {VERSION}")
    params, mission = data.get("params"), data.get("mission", [])
    if not isinstance(params, dict) or not all(
            isinstance(k, str) and isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for k, v in params.items()):
        raise ValueError("\"params\" must map names to finite numbers")
    if not isinstance(mission, list) or not all(isinstance(item, dict) for item in mission):
        raise ValueError("\"mission\" must be a list of items")
    return Stored({k: float(v) for k, v in params.items()}, mission)


def encode(stored: Stored) -> str:
    """The file text for stored (stable key order, so unchanged state writes identical files)."""
    return json.dumps({"format": FORMAT, "version": VERSION, "params": dict(sorted(stored.params.items())),
                       "mission": stored.mission}, indent=1) + "\n"


def _aside(path: Path) -> Path:
    candidate, n = path.with_name(path.name + ".bad"), 0
    while candidate.exists():
        n += 1
        candidate = path.with_name(f"{path.name}.bad.{n}")
    return candidate


def load(path: str | Path) -> LoadResult:
    """Read path; a missing file is an empty store, a bad one is moved aside with a message."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return LoadResult(Stored())
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
    else:
        try:
            return LoadResult(decode(text))
        except ValueError as exc:
            reason = str(exc)
    aside = _aside(path)
    try:
        path.rename(aside)
    except OSError as exc:
        return LoadResult(Stored(), f"{path}: unusable ({reason}) and cannot be moved aside ({exc.strerror}); "
                                    "using defaults and not saving", may_save=False)
    return LoadResult(Stored(), f"{path}: unusable ({reason}); kept as {aside.name}, using defaults")


def save(path: str | Path, stored: Stored) -> None:
    """Write stored to path atomically; raises OSError when the directory is not writable."""
    write_atomically(path, encode(stored))


class Keeper:
    """What --params-file keeps for a running vehicle: loaded once at start, saved whenever the parameters a
    ground station set or the mission change. Without a file (path None) it keeps nothing and saves nothing."""

    def __init__(self, path: Path | None) -> None:
        """Load path (a bad file is set aside: message says so, for the operator)."""
        self.path = path
        loaded = load(path) if path is not None else LoadResult(Stored())
        self.stored, self.message, self._may_save = loaded.stored, loaded.message, loaded.may_save
        self._mission: list[dict] | None = None  # the mission as last seen (None before watch)

    def watch(self, mission: list[dict]) -> None:
        """The mission as the vehicle booted with it: later changes of it are saved."""
        self._mission = mission

    def update(self, changed: dict[str, float], mission: list[dict]) -> bool:
        """Take the parameters set since the last update and the mission as it is now; True when either moved
        (the store is then to be saved)."""
        moved = mission != self._mission
        if changed:
            self.stored = Stored({**self.stored.params, **changed}, self.stored.mission)
        if moved:
            self.stored, self._mission = Stored(self.stored.params, mission), mission
        return bool(changed) or moved

    def save(self) -> str | None:
        """Write the store now (when there is a file that may be written); the operator's message when it cannot be."""
        if self.path is None or not self._may_save:
            return None
        try:
            save(self.path, self.stored)
        except OSError as exc:
            return f"{self.path}: cannot save parameters ({exc.strerror})"
        return None
