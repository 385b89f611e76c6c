"""Start-up cost: what a user waits for when starting a `uvsitl` command, this checkout beside two baselines.

The baselines are the release before the compiled core (BASELINE) and the main this work started from (MAIN),
each a checkout of bench.baseline, measured in the same run, rounds interleaved.

Run: .venv/bin/python -m bench.startup [--repeats N] [--no-cold]

Every figure is a command line run as a child process through the checkout's `uvsitl` console script, in a
scratch directory, timed from spawn (bench.child_cost): nothing is imported from the program, so the figures
stay comparable across a restructuring. Warm (the numba cache filled by an untimed run first), best of
--repeats wall times each: `uvsitl run` (paced, loopback, no Zenoh: as the tests and CI start it) from spawn to
its "uvsitl ready:" line, with its peak RSS up to that line (the kernel's high-water mark), and the same with
its Zenoh session; `simulate --target 12 --json` (the paper's dive), `simulate --target 12 --duration 1500`,
`plan --target 12`, `--help`, each to its exit. Cold (skipped with --no-cold, ~2-3 minutes a side that compiles):
each command once on an empty NUMBA_CACHE_DIR of its own, as a fresh machine or CI job runs it: `run --speedup
max` (as CI starts it) and paced to the ready line, `simulate --target 12`, a small `montecarlo`. When this
checkout's program (everything outside bench/) is MAIN's, MAIN is not measured again: its figures are this
checkout's. The JSON has every run's wall and CPU time (user + system, less sensitive to other load on the
machine than the wall clock) and load average, and a -X importtime profile of each side's `run` start: the
self time summed by top-level package and the imports with the largest cumulative time.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from bench.baseline import checkout, python_of, same_source
from bench.child_cost import child_env, run_to_exit, run_to_line, uvsitl_command
from bench.common import Figure, Result, print_figures

BASELINE, MAIN = "c382572", "2425542"
REPEATS = 3
READY = "uvsitl ready:"
LOOPBACK = ["--mavlink-listen", "udp:127.0.0.1:0", "--mavlink-out", "none"]
RUN = ["run", *LOOPBACK, "--no-zenoh", "--speedup", "1"]
RUN_ZENOH = ["run", *LOOPBACK, "--zenoh-listen", "tcp/127.0.0.1:0", "--speedup", "1"]
RUN_MAX = ["run", *LOOPBACK, "--no-zenoh", "--speedup", "max"]
WARM = {"run": RUN, "run_zenoh": RUN_ZENOH, "simulate_json": ["simulate", "--target", "12", "--json"],
        "simulate_1500": ["simulate", "--target", "12", "--duration", "1500"], "plan": ["plan", "--target", "12"],
        "help": ["--help"]}
COLD = {"run_max": RUN_MAX, "run": RUN, "simulate": ["simulate", "--target", "12"],
        "montecarlo": ["montecarlo", "--target", "12", "--runs", "256"]}
READY_S, READY_MB, QUICK_S = 0.5, 100.0, 0.3
COLD_READY_S, COLD_SIMULATE_S, COLD_MONTECARLO_S = 10.0, 10.0, 20.0
IMPORTS_SHOWN = 15


def _measure(command: list[str], argv: list[str], cwd: Path, **env: str) -> dict:
    """One run of argv: to the ready line for `run`, else to its exit."""
    full = child_env(**env)
    if argv[0] == "run":
        r = run_to_line(command + argv, READY, full, cwd)
        return {"wall_s": r.wall_s, "cpu_s": r.cpu_s, "peak_rss_mb": r.hwm_mb, "rss_mb": r.rss_mb, "pss_mb": r.pss_mb,
                "exit_code": r.code, "load_avg_1min": r.load_avg_1min, "printed": r.before}
    e = run_to_exit(command + argv, full, cwd)
    return {"wall_s": e.wall_s, "cpu_s": e.cpu_s, "peak_rss_mb": e.max_rss_mb, "load_avg_1min": e.load_avg_1min}


def importtime(command: list[str], cwd: Path) -> dict:
    """A `run` start under PYTHONPROFILEIMPORTTIME, up to the ready line: every import's self time (s) in all,
    summed by top-level package, and the imports with the largest cumulative time."""
    lines = _measure(command, RUN, cwd, PYTHONPROFILEIMPORTTIME="1")["printed"]
    rows = []
    for line in lines:
        if line.startswith("import time:") and "|" in line and "self [us]" not in line:
            self_us, cumulative_us, name = line[len("import time:"):].split("|")
            rows.append((name.rstrip(), int(self_us), int(cumulative_us)))  # name indented 2 spaces a level
    by_package: dict[str, float] = {}
    for name, self_us, _ in rows:
        top = name.strip().split(".")[0]
        by_package[top] = by_package.get(top, 0.0) + self_us / 1e6
    biggest = sorted(rows, key=lambda r: -r[2])[:IMPORTS_SHOWN]
    return {"total_self_s": sum(r[1] for r in rows) / 1e6,
            "self_s_by_package": dict(sorted(by_package.items(), key=lambda kv: -kv[1])[:IMPORTS_SHOWN]),
            "largest_cumulative": [{"import": name.strip(), "depth": (len(name) - len(name.lstrip()) - 1) // 2,
                                    "cumulative_s": c / 1e6, "self_s": s / 1e6} for name, s, c in biggest]}


def _best(runs: list[dict]) -> dict:
    return min(runs, key=lambda r: r["wall_s"])


def measure(repeats: int, cold: bool) -> Result:
    began = time.perf_counter()
    sides: dict[str, str] = {"this": sys.executable, BASELINE: python_of(checkout(BASELINE))}
    main_is_this = same_source(MAIN)
    if not main_is_this:
        sides[MAIN] = python_of(checkout(MAIN))
    commands = {name: uvsitl_command(python) for name, python in sides.items()}
    warm: dict[str, dict[str, list[dict]]] = {name: {what: [] for what in WARM} for name in sides}
    cold_runs: dict[str, dict[str, dict]] = {}
    profiles = {}
    with tempfile.TemporaryDirectory(prefix="uvsitl-startup-") as scratch:
        cwd = Path(scratch)
        for command in commands.values():  # untimed: fills each checkout's numba cache and .pyc files
            for argv in (RUN, WARM["simulate_json"], WARM["plan"]):
                _measure(command, argv, cwd)
        for _ in range(repeats):
            for name, command in commands.items():
                for what, argv in WARM.items():
                    warm[name][what].append(_measure(command, argv, cwd))
        for name, command in commands.items():
            profiles[name] = importtime(command, cwd)
        if cold:
            for name, command in commands.items():
                cold_runs[name] = {}
                for what, argv in COLD.items():
                    with tempfile.TemporaryDirectory(prefix="uvsitl-numba-", dir=scratch) as cache:
                        cold_runs[name][what] = _measure(command, argv, cwd, NUMBA_CACHE_DIR=cache)
    if main_is_this:
        warm[MAIN], cold_runs[MAIN], profiles[MAIN] = warm["this"], cold_runs.get("this"), profiles["this"]
    best = {name: {what: _best(runs) for what, runs in by.items()} for name, by in warm.items()}
    figures = _warm_figures(best)
    if cold:
        figures += _cold_figures(cold_runs)
    loads = [r["load_avg_1min"] for by in warm.values() for runs in by.values() for r in runs]
    notes = [f"load average (1 min) {min(loads):.2f}-{max(loads):.2f} during the warm runs on "
             f"{os.cpu_count()} CPUs: wall times are the machine's as much as the program's; "
             "CPU times are in the details"]
    if cold:
        cold_loads = [r["load_avg_1min"] for by in cold_runs.values() if by for r in by.values()]
        notes.append(f"load average (1 min) {min(cold_loads):.2f}-{max(cold_loads):.2f} at the ends of the "
                     "empty-cache runs")
    if main_is_this:
        notes.append(f"this checkout's program is {MAIN}'s: measured once, reported for both")
    details = {"baseline": BASELINE, "main": MAIN, "repeats": repeats, "commands": {**WARM, **{
        f"cold_{k}": v for k, v in COLD.items()}}, "best": best, "warm_runs": warm, "cold": cold_runs,
        "importtime_run": profiles, "main_is_this_checkout": main_is_this}
    return Result("startup", figures, details, notes, time.perf_counter() - began)


def _of(runs: dict[str, dict[str, dict]], what: str, key: str) -> dict[str, float]:
    """key of command what's record, by side."""
    return {name: by[what][key] for name, by in runs.items()}


def _seconds(runs: dict[str, dict[str, dict]], what: str, label: str, target: str,
             meets: Callable[[dict[str, float]], bool] | None) -> Figure:
    """A wall-time figure of this checkout, the baselines' beside it, each side's CPU time (s) in brackets: on a
    loaded machine the wall clock misleads."""
    wall, cpu = _of(runs, what, "wall_s"), _of(runs, what, "cpu_s")
    beside = "; ".join(f"{name}: {wall[name]:.2f} s (CPU {cpu[name]:.2f})" for name in (BASELINE, MAIN))
    return Figure(label, wall["this"], "s", f"{beside}; this CPU {cpu['this']:.2f} s", target,
                  None if meets is None else meets(wall))


def _warm_figures(best: dict[str, dict[str, dict]]) -> list[Figure]:
    rss = _of(best, "run", "peak_rss_mb")
    under = lambda limit: lambda wall: wall["this"] <= limit  # noqa: E731
    no_slower = lambda wall: wall["this"] <= wall[BASELINE]  # noqa: E731
    return [
        _seconds(best, "run", "run --speedup 1 (no Zenoh): spawn to ready line, warm cache", f"<= {READY_S:g} s",
                 under(READY_S)),
        Figure("run --speedup 1 (no Zenoh): peak RSS up to the ready line", rss["this"], "MB",
               f"{BASELINE}: {rss[BASELINE]:.0f} MB; {MAIN}: {rss[MAIN]:.0f} MB", f"<= {READY_MB:g} MB",
               rss["this"] <= READY_MB),
        _seconds(best, "run_zenoh", "run --speedup 1 with its Zenoh session: spawn to ready line", "report", None),
        _seconds(best, "simulate_json", "simulate --target 12 --json (the paper's dive)", f"<= {BASELINE}'s",
                 no_slower),
        _seconds(best, "simulate_1500", "simulate --target 12 --duration 1500", f"<= {BASELINE}'s", no_slower),
        _seconds(best, "plan", "plan --target 12", f"<= {QUICK_S:g} s", under(QUICK_S)),
        _seconds(best, "help", "--help", f"<= {QUICK_S:g} s", under(QUICK_S)),
    ]


def _cold_figures(cold: dict[str, dict[str, dict]]) -> list[Figure]:
    rows = (("run_max", "run --speedup max: spawn to ready line, empty numba cache", COLD_READY_S),
            ("run", "run --speedup 1: spawn to ready line, empty numba cache", COLD_READY_S),
            ("simulate", "simulate --target 12, empty numba cache", COLD_SIMULATE_S),
            ("montecarlo", f"montecarlo --target 12 --runs {COLD['montecarlo'][-1]}, empty numba cache",
             COLD_MONTECARLO_S))
    return [_seconds(cold, what, label, f"<= {target:g} s", lambda wall, t=target: wall["this"] <= t)
            for what, label, target in rows]


def run() -> Result:
    """The benchmark with its defaults (python -m bench startup), the cold-cache runs included."""
    return measure(REPEATS, cold=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=REPEATS, help=f"warm runs of each command, best kept (default "
                                                                 f"{REPEATS})")
    p.add_argument("--no-cold", action="store_true", help="skip the empty-cache runs (minutes of compiling)")
    args = p.parse_args(argv)
    result = measure(args.repeats, cold=not args.no_cold)
    result.write()
    print_figures(result)
    for note in result.notes:
        print(f"  note: {note}")
    print(json.dumps({"best": result.details["best"], "cold": result.details["cold"],
                      "importtime_run": result.details["importtime_run"]}, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
