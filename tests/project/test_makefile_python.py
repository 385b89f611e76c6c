"""The Makefile picks the newest working Python >= 3.11 on PATH, and says in one line when there is none.

Each case runs `make -n test` (nothing executed but the Makefile's probes) for a venv that does not exist
yet, with a PATH of one folder holding only the interpreters the case names: links to this Python, and
stand-ins that fail as a pyenv shim of an unselected version does or report a version below 3.11.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.paths import ROOT

MAKE = shutil.which("make")
REAL = os.path.realpath(sys.executable)
SHIM = "#!/bin/sh\necho 'pyenv: {name}: command not found' >&2\nexit 127\n"   # exists on PATH, does not run
TOO_OLD = "#!/bin/sh\nexit 1\n"   # answers the version probe as a Python 3.10 would

pytestmark = [pytest.mark.sitl,  # make, and the interpreters its probes run
              pytest.mark.skipif(MAKE is None, reason="no make on PATH")]


def path_of(tmp_path: Path, real: tuple[str, ...] = (), shims: tuple[str, ...] = (),
            too_old: tuple[str, ...] = ()) -> str:
    """A PATH of one folder holding only the named interpreters."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for name in real:
        (bin_dir / name).symlink_to(REAL)
    for names, script in ((shims, SHIM), (too_old, TOO_OLD)):
        for name in names:
            (bin_dir / name).write_text(script.format(name=name))
            (bin_dir / name).chmod(0o755)
    return str(bin_dir)


def make_n_test(tmp_path: Path, path: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([MAKE, "-n", "--no-print-directory", "-C", str(ROOT), "test", f"VENV={tmp_path / 'venv'}",
                           *args], env={"PATH": path}, capture_output=True, text=True, timeout=60)


def venv_python(run: subprocess.CompletedProcess) -> str:
    assert run.returncode == 0, run.stderr
    return next(line for line in run.stdout.splitlines() if " -m venv " in line).split()[0]


def test_the_newest_working_python_is_taken(tmp_path):
    path = path_of(tmp_path, real=("python3.12", "python3.11", "python3"))
    assert venv_python(make_n_test(tmp_path, path)) == "python3.12"


def test_a_shim_that_does_not_run_and_a_too_old_python_are_passed_over(tmp_path):
    path = path_of(tmp_path, real=("python3.11",), shims=("python3.13",), too_old=("python3.12", "python3"))
    assert venv_python(make_n_test(tmp_path, path)) == "python3.11"


def test_plain_python3_is_the_last_resort(tmp_path):
    path = path_of(tmp_path, real=("python3",), shims=("python3.13", "python3.11"))
    assert venv_python(make_n_test(tmp_path, path)) == "python3"


def test_no_python_is_one_line_saying_what_is_missing(tmp_path):
    run = make_n_test(tmp_path, path_of(tmp_path, shims=("python3.13", "python3.12"), too_old=("python3",)))
    assert run.returncode != 0 and run.stdout == ""
    (line,) = run.stderr.strip().splitlines()
    assert "no Python >= 3.11 on PATH (tried python3.13 python3.12 python3.11 python3)" in line
    assert "make PYTHON=" in line


def test_make_python_overrides_the_search(tmp_path):
    assert venv_python(make_n_test(tmp_path, path_of(tmp_path), f"PYTHON={REAL}")) == REAL
