"""The suite's compiled core on a fresh machine: compiled once, by `uvsitl warm`, before any test.

On an empty numba cache (a fresh clone or machine, as CI runs the suite) each process would compile what it calls
first, the two workers' often the same kernels at once: ~130 s of the suite's CPU on two cores, against warm's
~40 s. So a session on xdist's workers (`make test`) warms it before they start (tests/conftest.py), as
docs/sitl.md tells a CI pipeline to, with its progress on the terminal; what warm printed is kept in a file named
by the RECORD variable, which the warm test reads as an empty cache's warm.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from firmware_sim.jit import cache_root

RECORD = "UVSITL_TEST_WARM_RECORD"  # environment: the file with what the session's `uvsitl warm` printed


def warm_if_empty(say: Callable[[str], object]) -> None:
    """`uvsitl warm` when the cache (firmware_sim.jit.cache_root) is empty, each line it prints passed to say;
    its exit code, stdout and stderr written to a file of its own, named in os.environ[RECORD]."""
    root = cache_root()
    if root.is_dir() and any(root.iterdir()):
        return
    say(f"empty numba cache ({root}): uvsitl warm first")
    with tempfile.TemporaryFile("w+") as stderr:
        child = subprocess.Popen([sys.executable, "-m", "uvsitl.cli", "warm"], stdout=subprocess.PIPE,
                                 stderr=stderr, text=True)
        stdout = []
        for line in child.stdout:
            stdout.append(line)
            say(line.rstrip())
        code = child.wait()
        stderr.seek(0)
        record = Path(tempfile.mkdtemp(prefix="uvsitl-warm-")) / "warm.json"
        record.write_text(json.dumps({"returncode": code, "stdout": "".join(stdout), "stderr": stderr.read()}))
    os.environ[RECORD] = str(record)


def recorded() -> subprocess.CompletedProcess | None:
    """What the session's warm of an empty cache printed; None when the session began on a filled cache."""
    record = os.environ.get(RECORD)
    return subprocess.CompletedProcess(["warm"], **json.loads(Path(record).read_text())) if record else None


def forget() -> None:
    """The record removed."""
    if RECORD in os.environ:
        shutil.rmtree(Path(os.environ.pop(RECORD)).parent, ignore_errors=True)
