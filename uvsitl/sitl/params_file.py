"""Parameters and the mission kept across restarts in --params-file (the SITL's EEPROM).

The file is JSON written atomically (a temporary file in the same directory, then rename), so a
crash mid-write leaves the previous file. A file that is not ours or not readable is never
overwritten: it is moved aside to FILE.bad (FILE.bad.1, ... if taken) with a clear message, and the
defaults are used. A read-only file (no write permission bit, or not writable by this user) is left
alone: its values are used, if it has good ones, and nothing is saved to it.
"""

from __future__ import annotations

import json
import os
import reprlib
import stat
from dataclasses import dataclass, field
from pathlib import Path

from gcs_tools.yaml_loader import finite
from uvsitl.sitl.files import write_atomically

FORMAT = "uvsitl-params"
VERSION = 1
# The largest file this uvsitl writes: its ~100 parameters and a full mission (700 items, ~280 bytes each in
# encode()'s layout) come to ~200 kB. A larger file is not one of ours: set aside unread, so a corrupt or
# hostile one costs no parse time or memory.
MAX_FILE_BYTES = 1 << 20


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
    try:
        data = json.loads(text)
    except RecursionError:  # nesting deeper than json parses
        raise ValueError("nested too deeply") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"not a uvsitl parameters file (no \"format\": \"{FORMAT}\")")
    if data.get("version") != VERSION:
        raise ValueError(f"version {reprlib.repr(data.get('version'))}, this uvsitl reads version {VERSION}")
    params, mission = data.get("params"), data.get("mission", [])
    if not isinstance(params, dict):
        raise ValueError("\"params\" must map names to finite numbers")
    values = {name: _finite(name, value) for name, value in params.items()}
    if not isinstance(mission, list) or not all(isinstance(item, dict) for item in mission):
        raise ValueError("\"mission\" must be a list of items")
    return Stored(values, mission)


def _finite(name: str, value: object) -> float:
    """A stored value as a float; ValueError unless it is a finite JSON number (a JSON integer may have any
    number of digits: one beyond a float's range is refused too)."""
    number = finite(value)
    if number is None:
        raise ValueError(f"\"params\" must map names to finite numbers, not {reprlib.repr(name)}: "
                         f"{reprlib.repr(value)}")
    return number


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


def _read_only(path: Path) -> bool:
    """path exists and may not be written: no write permission bit at all (as chmod a-w leaves it, which
    root's access() ignores), or not writable by this user."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return False
    return stat.S_ISREG(mode) and (not mode & 0o222 or not os.access(path, os.W_OK))


def _read(path: Path) -> str:
    """The file's text; ValueError saying why when it is larger than MAX_FILE_BYTES or not UTF-8."""
    with path.open("rb") as f:
        raw = f.read(MAX_FILE_BYTES + 1)
    if len(raw) > MAX_FILE_BYTES:
        raise ValueError(f"larger than {MAX_FILE_BYTES} bytes, more than uvsitl writes")
    return raw.decode("utf-8")


def load(path: str | Path) -> LoadResult:
    """Read path; a missing file is an empty store, a bad one is moved aside with a message, a read-only one
    is used and never saved to (a message says so)."""
    path = Path(path)
    locked = _read_only(path)
    try:
        stored = decode(_read(path))
    except FileNotFoundError:
        return LoadResult(Stored())
    except OSError as exc:
        reason = exc.strerror or str(exc)
    except ValueError as exc:  # UnicodeDecodeError and json's errors among them
        reason = str(exc)
    else:
        if locked:
            return LoadResult(stored, f"{path}: read-only; using its values, saving no changes", may_save=False)
        return LoadResult(stored)
    if locked:
        return LoadResult(Stored(), f"{path}: unusable ({reason}) and read-only, so left alone; "
                                    "using defaults and not saving", may_save=False)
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
