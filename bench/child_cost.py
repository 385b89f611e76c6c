"""What a `uvsitl` command costs as the process a user starts: wall and CPU time, peak RSS, the time to a line
it prints, and the memory of a process tree, all read from outside (os.wait4, /proc), never from its internals.

Peak RSS up to a line is the kernel's high-water mark of the process (VmHWM in /proc/<pid>/status) read as
the line arrives; peak RSS of a whole run is os.wait4's ru_maxrss for that child alone (RUSAGE_CHILDREN would
be the largest of every child ever waited for). A tree's memory is the sum over its processes of RSS (what
`ps` shows; pages shared between them, the libraries' code, counted once for each) and of PSS (each shared
page split between its sharers: the sum is what the tree takes from the machine).
"""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

MB = 1024 * 1024
CLOCK_TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")


def uvsitl_command(python: str) -> list[str]:
    """The `uvsitl` console script beside python (the venv's), as a user runs it; `python -m uvsitl.cli` when the
    venv has none."""
    script = Path(python).parent / "uvsitl"
    return [str(script)] if script.exists() else [python, "-m", "uvsitl.cli"]


def child_env(**extra: str) -> dict[str, str]:
    """This environment with extra added, less PYTHONPATH (each side imports its own checkout) and
    PYTHONDONTWRITEBYTECODE: a user's Python keeps the .pyc files it compiles, and without them every start would
    compile the program's modules again."""
    dropped = ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE")
    return {k: v for k, v in os.environ.items() if k not in dropped} | extra


@dataclass(frozen=True)
class Exited:
    """A command run to its exit: wall and CPU time (user + system, s), its peak RSS (MB), exit code."""

    wall_s: float
    cpu_s: float
    max_rss_mb: float
    code: int
    load_avg_1min: float


@dataclass(frozen=True)
class Ready:
    """A long-running command up to a line it prints: wall and CPU time (s) from spawn to the line, the peak RSS
    (MB) up to it and the RSS and PSS at it, the lines printed before it; then its exit code after SIGINT and
    the peak RSS of its whole life."""

    wall_s: float
    cpu_s: float
    hwm_mb: float
    rss_mb: float
    pss_mb: float
    before: list[str]
    code: int
    life_max_rss_mb: float
    load_avg_1min: float


def _reap(proc: subprocess.Popen) -> tuple[int, float, float]:
    """Wait for proc: (exit code, CPU s, peak RSS MB) of that child alone."""
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, usage.ru_utime + usage.ru_stime, usage.ru_maxrss * 1024 / MB


def run_to_exit(argv: list[str], env: dict[str, str], cwd: Path, timeout_s: float = 600.0) -> Exited:
    """Run argv to its exit (stdout discarded); RuntimeError with the end of its stderr if it fails."""
    with tempfile.TemporaryFile() as err:
        began = time.perf_counter()
        proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err, env=env,
                                cwd=cwd)
        killer = threading.Timer(timeout_s, proc.kill)
        killer.start()
        try:
            code, cpu_s, rss_mb = _reap(proc)
        finally:
            killer.cancel()
        wall_s = time.perf_counter() - began
        if code != 0:
            err.seek(0)
            tail = err.read().decode(errors="replace").strip().splitlines()[-3:]
            raise RuntimeError(f"{' '.join(argv)} exited with code {code}: {' | '.join(tail)}")
    return Exited(wall_s, cpu_s, rss_mb, code, os.getloadavg()[0])


def status_kb(pid: int) -> dict[str, int]:
    """The kB fields of /proc/<pid>/status (VmRSS, VmHWM, ...)."""
    out = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        if value.strip().endswith(" kB"):
            out[key] = int(value.split()[0])
    return out


def pss_mb(pid: int) -> float:
    """The proportional set size of pid (MB): its private pages plus its share of each shared one."""
    for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
        if line.startswith("Pss:"):
            return int(line.split()[1]) / 1024
    return 0.0


def cpu_s(pid: int) -> float:
    """User + system CPU time pid has used so far (s)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
    return (int(fields[11]) + int(fields[12])) * CLOCK_TICK_S


def run_to_line(argv: list[str], prefix: str, env: dict[str, str], cwd: Path, timeout_s: float = 600.0) -> Ready:
    """Spawn argv, time it to the first line (stdout or stderr) starting with prefix, read its memory there, then
    stop it with SIGINT; RuntimeError if it exits first or says nothing of the kind within timeout_s."""
    began = time.perf_counter()
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env=env, cwd=cwd, text=True, start_new_session=True)
    killer = threading.Timer(timeout_s, proc.kill)
    killer.start()
    before: list[str] = []
    seen = None
    try:
        for line in proc.stdout:
            if line.startswith(prefix):
                wall_s = time.perf_counter() - began
                used_s, kb, pss = cpu_s(proc.pid), status_kb(proc.pid), pss_mb(proc.pid)
                seen = Ready(wall_s, used_s, kb["VmHWM"] / 1024, kb["VmRSS"] / 1024, pss, before, 0, 0.0,
                             os.getloadavg()[0])
                proc.send_signal(signal.SIGINT)
                break
            before.append(line.rstrip("\n"))
        for _ in proc.stdout:
            pass
        code, _, life_mb = _reap(proc)
    finally:
        killer.cancel()
        if proc.returncode is None:
            proc.kill()
            _reap(proc)
        proc.stdout.close()
    if seen is None:
        raise RuntimeError(f"{' '.join(argv)} exited with code {code} before a {prefix!r} line: "
                           f"{' | '.join(before[-3:])}")
    return Ready(**{**seen.__dict__, "code": code, "life_max_rss_mb": life_mb})


def descendants(root: int) -> list[int]:
    """root and every process below it (from each process's parent in /proc/<pid>/stat)."""
    parent = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parent[int(entry.name)] = int((entry / "stat").read_text().rpartition(")")[2].split()[1])
            except (OSError, IndexError, ValueError):  # exited while we looked
                continue
    tree, frontier = [root], [root]
    while frontier:
        frontier = [pid for pid, ppid in parent.items() if ppid in frontier]
        tree += frontier
    return tree


def tree_memory(root: int) -> dict[str, float]:
    """Processes, summed RSS (MB) and summed PSS (MB) of root and its descendants, right now."""
    rss = pss = 0.0
    count = 0
    for pid in descendants(root):
        try:
            rss += status_kb(pid).get("VmRSS", 0) / 1024
            pss += pss_mb(pid)
        except OSError:
            continue
        count += 1
    return {"processes": count, "rss_mb": rss, "pss_mb": pss}

