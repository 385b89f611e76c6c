"""A baseline commit of this repository, checked out once as a git worktree with its own venv, to time it side by side.

The checkout and its venv live under bench/.baseline/<commit> (git-ignored) and are reused by later runs;
`run_python` runs a snippet there with the baseline's interpreter, so both sides are measured in the
same run on the same machine.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
HOME = REPO / "bench" / ".baseline"
READY = ".venv/.bench-ready"


def checkout(commit: str) -> Path:
    """The worktree of commit with its venv, created on first use (a few minutes: pip installs the project)."""
    tree = HOME / commit
    if (tree / READY).exists():
        return tree
    if not tree.exists():
        HOME.mkdir(parents=True, exist_ok=True)
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree), commit], check=True,
                       capture_output=True)
    subprocess.run([sys.executable, "-m", "venv", str(tree / ".venv")], check=True)
    subprocess.run([str(tree / ".venv/bin/python"), "-m", "pip", "install", "--quiet", "-e", str(tree)], check=True)
    (tree / READY).touch()
    return tree


def python_of(tree: Path) -> str:
    """The interpreter of a checkout's venv."""
    return str(tree / ".venv/bin/python")


def run_python(python: str, code: str, cwd: Path, **env: str) -> str:
    """stdout of `python -c code` run in cwd with env added to this environment (PYTHONPATH cleared)."""
    full = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | env
    out = subprocess.run([python, "-c", code], cwd=cwd, env=full, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{python} failed: {out.stderr.strip()}")
    return out.stdout


def same_source(commit: str) -> bool:
    """True when this checkout's files outside bench/ are commit's, untracked ones included: measuring it beside
    commit would time the same program twice."""
    outside = ["--", ".", ":(exclude)bench"]
    changed = subprocess.run(["git", "-C", str(REPO), "diff", "--quiet", commit, *outside], check=False).returncode
    untracked = subprocess.run(["git", "-C", str(REPO), "ls-files", "--others", "--exclude-standard", *outside],
                               check=True, capture_output=True, text=True).stdout.strip()
    return changed == 0 and not untracked
