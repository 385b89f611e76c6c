"""Fleet scale: what `uvsitl fleet --count N` costs as N grows, in memory, idle CPU and deadline misses.

Its processes' memory, RSS per added vehicle, CPU while idle and each vehicle's deadline misses, at --speedup 1
for a few N and for one N at --speedup 10.

Run: .venv/bin/python -m bench.fleet_scale [--sizes 4,16,100] [--idle S] [--fast N] [--baseline COMMIT]
[--baseline-max N] [-- FLEET_OPTION ...]

Each fleet is the command a user starts (this checkout's `uvsitl` console script, bench.child_cost), with its
own router on a free loopback port and --summary-dir; options after `--` go to every fleet (say `--processes
2`). From spawn to its "uvsitl fleet ready:" line is the start; then it idles --idle wall seconds while the
memory of the fleet's process tree (every process under it, however the fleet is built: one per vehicle or one
for all) is sampled: the summed RSS (shared library pages counted once a process) and PSS (what the tree takes
from the machine), the largest sample kept; the tree's CPU over the idle window. Then SIGINT, and each
vehicle's deadline misses (ticks later than sitl.miss_tolerance_s) over its whole run, start included, from the
--summary-json it left. Beside each fleet, over its idle window, a bare process that does nothing but sleep to
a deadline every tick (2.5 ms, as a vehicle at 400 Hz) counts its wakes later than the same tolerance: the share
the machine itself allows any paced process then, the floor under the fleet's. RSS per added vehicle is the
slope between the two largest sizes flown. A size whose memory, extrapolated from the smaller ones, would take
more than half the machine's available memory is left out (noted). The baseline (--baseline, default MAIN, a
commit checked out with its own venv by bench.baseline) flies the sizes up to --baseline-max beside this
checkout, fleet after fleet, when this checkout's program differs from the baseline's. Targets: 100 vehicles at --speedup 1 with <= 0.5 % misses
per vehicle, <= 2 GB in all and <= 5 MB per added vehicle; the --speedup 10 fleet with <= 0.5 % misses.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from bench.baseline import checkout, python_of, same_source
from bench.child_cost import child_env, cpu_s, descendants, tree_memory, uvsitl_command
from bench.common import Figure, Result, print_figures

MAIN = "2425542"
SIZES = (4, 16, 100)
FAST_COUNT, FAST_SPEEDUP = 16, "10"
IDLE_S = 30.0
SAMPLE_S = 2.0
MAIN_MAX = 16
READY = "uvsitl fleet ready:"
SLEEPER_PERIOD_S = 0.0025  # the bare process's deadline grid: a vehicle's tick at 400 Hz
MISS_TOLERANCE_S = 1e-3    # sitl.miss_tolerance_s's default: the lateness the vehicles count as a miss
SLEEPER = '''
import json, sys, time
period, duration, tolerance = (float(a) for a in sys.argv[1:4])
clock, late, n = time.monotonic, 0, 0
due = clock() + period
end = due + duration
while due < end:
    wait = due - clock()
    if wait > 0:
        time.sleep(wait)
    late += clock() - due > tolerance
    n += 1
    due += period
print(json.dumps({"wakes": n, "late": late}))
'''
START_TIMEOUT_S, STOP_TIMEOUT_S = 900.0, 300.0
MISS_SHARE, TOTAL_MB, PER_VEHICLE_MB = 0.005, 2048.0, 5.0
FIRST_GUESS_MB = 200.0  # RSS a vehicle is assumed to take before any fleet has been measured
MEMORY_SHARE = 0.5      # of MemAvailable a fleet may be expected to take


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def available_mb() -> float:
    """MemAvailable of /proc/meminfo (MB): what the machine can give without swapping."""
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemAvailable:"):
            return int(line.split()[1]) / 1024
    return 0.0


def tree_cpu_s(root: int) -> float:
    """CPU time (s) used so far by root and its descendants still running."""
    total = 0.0
    for pid in descendants(root):
        try:
            total += cpu_s(pid)
        except OSError:
            continue
    return total


def fly(python: str, count: int, speedup: str, idle_s: float, extra: list[str]) -> dict:
    """One fleet: its start, memory and idle CPU, and each vehicle's misses from its summary."""
    with tempfile.TemporaryDirectory(prefix="uvsitl-fleet-scale-") as folder:
        summaries = Path(folder, "summaries")
        summaries.mkdir()
        argv = uvsitl_command(python) + ["fleet", "--count", str(count), "--speedup", speedup, "--zenoh-listen",
                                         free_endpoint(), "--summary-dir", str(summaries), *extra]
        lines: queue.Queue[str | None] = queue.Queue()
        began = time.perf_counter()
        proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                env=child_env(), cwd=folder, text=True, start_new_session=True)
        reader = threading.Thread(target=_pump, args=(proc.stdout, lines), daemon=True)
        reader.start()
        printed: list[str] = []
        try:
            start_s = _wait_ready(lines, printed, began)
            samples, cpu0, t0 = [], tree_cpu_s(proc.pid), time.perf_counter()
            sleeper = subprocess.Popen([sys.executable, "-c", SLEEPER, str(SLEEPER_PERIOD_S), str(idle_s),
                                        str(MISS_TOLERANCE_S)], stdout=subprocess.PIPE, text=True)
            while (left := t0 + idle_s - time.perf_counter()) > 0:
                time.sleep(min(SAMPLE_S, left))
                samples.append(tree_memory(proc.pid) | {"at_s": time.perf_counter() - t0})
            idle_cpu_s, idle_wall_s = tree_cpu_s(proc.pid) - cpu0, time.perf_counter() - t0
            floor = json.loads(sleeper.communicate(timeout=STOP_TIMEOUT_S)[0])
            proc.send_signal(signal.SIGINT)
            code = proc.wait(STOP_TIMEOUT_S)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            reader.join(5.0)
            proc.stdout.close()
        runs = {int(p.stem.rpartition("-")[2]): json.loads(p.read_text()) for p in summaries.glob("vehicle-*.json")}
    if len(runs) != count:
        raise RuntimeError(f"fleet of {count}: {len(runs)} vehicles left a summary (exit code {code}): "
                           f"{' | '.join(printed[-3:])}")
    share = {sysid: r["lateness"]["deadline_misses"] / max(1, r["lateness"]["ticks"]) for sysid, r in runs.items()}
    peak = max(samples, key=lambda s: s["rss_mb"])
    return {"count": count, "speedup": speedup, "exit_code": code, "start_s": start_s, "idle_s": idle_wall_s,
            "rss_mb": peak["rss_mb"], "pss_mb": max(s["pss_mb"] for s in samples), "processes": peak["processes"],
            "idle_cpu_cores": idle_cpu_s / idle_wall_s, "miss_share_worst": max(share.values()),
            "miss_share_mean": sum(share.values()) / count, "worst_sysid": max(share, key=share.get),
            "ticks_per_vehicle_min": min(r["lateness"]["ticks"] for r in runs.values()),
            "lateness_p99_ms_worst": max(r["lateness"]["p99_ms"] for r in runs.values()),
            "load_avg_1min": os.getloadavg()[0], "memory_samples": samples,
            "machine_late_share": floor["late"] / max(1, floor["wakes"]),
            "misses": {sysid: r["lateness"]["deadline_misses"] for sysid, r in sorted(runs.items())}}


def _pump(stream, lines: queue.Queue) -> None:
    """Every line of stream into lines, then None: the fleet never blocks on a full pipe."""
    for line in stream:
        lines.put(line.rstrip("\n"))
    lines.put(None)


def _wait_ready(lines: queue.Queue, printed: list[str], began: float) -> float:
    """Wall s from spawn to the fleet's ready line; RuntimeError if it exits or stays silent first."""
    while True:
        try:
            line = lines.get(timeout=max(0.0, began + START_TIMEOUT_S - time.perf_counter()))
        except queue.Empty:
            raise RuntimeError(f"no fleet ready line within {START_TIMEOUT_S:g} s: "
                               f"{' | '.join(printed[-3:])}") from None
        if line is None:
            raise RuntimeError(f"the fleet exited before its ready line: {' | '.join(printed[-3:])}")
        printed.append(line)
        if line.startswith(READY):
            return time.perf_counter() - began


def _fits(count: int, flown: list[dict]) -> tuple[bool, float]:
    """Whether a fleet of count is expected to fit in MEMORY_SHARE of the available memory; its expected RSS (MB)."""
    if len(flown) >= 2:
        a, b = flown[-2], flown[-1]
        slope = (b["rss_mb"] - a["rss_mb"]) / (b["count"] - a["count"])
        expected = b["rss_mb"] + slope * (count - b["count"])
    elif flown:
        expected = flown[-1]["rss_mb"] / flown[-1]["count"] * count
    else:
        expected = FIRST_GUESS_MB * count
    return expected <= MEMORY_SHARE * available_mb(), expected


def sweep(sides: dict[str, str], sizes: dict[str, tuple[int, ...]], idle_s: float, extra: dict[str, list[str]],
          notes: list[str]) -> dict[str, list[dict]]:
    """Fleets of each size at --speedup 1, smallest first, the sides (name: interpreter) taking turns at each size
    so that they meet the same machine; a size left out of a side whose memory it would not fit."""
    flown: dict[str, list[dict]] = {name: [] for name in sides}
    for count in sorted({n for own in sizes.values() for n in own}):
        for name, python in sides.items():
            if count not in sizes[name]:
                continue
            fits, expected = _fits(count, flown[name])
            if not fits:
                notes.append(f"{name}: fleet of {count} left out: about {expected / 1024:.1f} GB expected, "
                             f"{available_mb() / 1024:.1f} GB available")
                continue
            flown[name].append(fly(python, count, "1", idle_s, extra[name]))
    return flown


def measure(sizes: tuple[int, ...], idle_s: float, fast: int, extra: list[str], base: str = MAIN,
            base_max: int = MAIN_MAX) -> Result:
    began = time.perf_counter()
    notes: list[str] = []
    sides = {"this": sys.executable}
    base_is_this = same_source(base)
    if not base_is_this:
        sides[base] = python_of(checkout(base))
    own_sizes = {"this": sizes, base: tuple(n for n in sizes if n <= base_max)}
    flown = sweep(sides, own_sizes, idle_s, {"this": extra, base: []}, notes)
    quick = {name: fly(python, fast, FAST_SPEEDUP, idle_s, extra if name == "this" else [])
             for name, python in sides.items() if fast}
    if base_is_this:
        flown[base], quick = flown["this"], quick | ({base: quick["this"]} if quick else {})
        notes.append(f"this checkout's program is {base}'s: measured once, reported for both")
    figures = [f for run in flown["this"] for f in _size_figures(run, flown[base], base)]
    figures += _slope_figures(flown, base)
    if quick:
        q, m = quick["this"], quick[base]
        figures.append(Figure(f"fleet of {fast} at --speedup {FAST_SPEEDUP}: deadline misses, worst vehicle",
                              q["miss_share_worst"] * 100, "%",
                              f"mean {q['miss_share_mean']:.2%}; {base}: {m['miss_share_worst']:.2%}",
                              f"<= {MISS_SHARE:.1%}", q["miss_share_worst"] <= MISS_SHARE))
        figures.append(_floor_figure(f"fleet of {fast} at --speedup {FAST_SPEEDUP}", q, m, base))
    loads = [r["load_avg_1min"] for runs in flown.values() for r in runs] + [r["load_avg_1min"] for r in quick.values()]
    if loads:
        notes.append(f"load average (1 min) {min(loads):.2f}-{max(loads):.2f} at the fleets' ends on {os.cpu_count()} "
                     "CPUs; each vehicle's misses include the fleet's start, while the other vehicles start too")
    details = {"baseline": base, "idle_s": idle_s, "fleet_options": extra, "speedup_1": flown, "fast": quick,
               "baseline_is_this_checkout": base_is_this}
    return Result("fleet_scale", figures, details, notes, time.perf_counter() - began)


def _floor_figure(what: str, run: dict, base_run: dict | None, base: str) -> Figure:
    """The bare process's late wakes beside a fleet (and beside the baseline's): the machine's floor then."""
    beside = f"{base}'s: {base_run['machine_late_share']:.2%}" if base_run else f"{base}: not flown"
    return Figure(f"{what}: a bare process beside it, wakes later than {MISS_TOLERANCE_S * 1e3:g} ms",
                  run["machine_late_share"] * 100, "%", beside, "report", None)


def _size_figures(run: dict, base_runs: list[dict], base: str) -> list[Figure]:
    """The figures of one fleet size at --speedup 1, each with its own context and the baseline's beside it."""
    n = run["count"]
    same = [m for m in base_runs if m["count"] == n]

    def beside(own: str, text) -> str:
        return f"{own}{base}: {text(same[0]) if same else 'not flown'}"

    share, at_100 = run["miss_share_worst"], n >= 100
    return [
        Figure(f"fleet of {n} at --speedup 1: deadline misses, worst vehicle", share * 100, "%",
               beside(f"mean {run['miss_share_mean']:.2%}; ",
                      lambda m: f"{m['miss_share_worst']:.2%} (mean {m['miss_share_mean']:.2%})"),
               f"<= {MISS_SHARE:.1%}", share <= MISS_SHARE),
        _floor_figure(f"fleet of {n} at --speedup 1", run, same[0] if same else None, base),
        Figure(f"fleet of {n}: RSS of its processes", run["rss_mb"] / 1024, "GB",
               beside(f"PSS {run['pss_mb'] / 1024:.2f} GB, {run['processes']} processes; ",
                      lambda m: f"{m['rss_mb'] / 1024:.2f} GB"),
               f"<= {TOTAL_MB / 1024:g} GB" if at_100 else "report", run["rss_mb"] <= TOTAL_MB if at_100 else None),
        Figure(f"fleet of {n}: CPU while idle, per vehicle", run["idle_cpu_cores"] / n * 100, "% of a core",
               beside(f"{run['idle_cpu_cores']:.2f} cores in all; ",
                      lambda m: f"{m['idle_cpu_cores'] / n:.1%} of a core"),
               "report", None),
        Figure(f"fleet of {n}: spawn to its ready line", run["start_s"], "s",
               beside("", lambda m: f"{m['start_s']:.1f} s"), "report", None),
    ]


def _slope_figures(flown: dict[str, list[dict]], base: str) -> list[Figure]:
    def slope(runs: list[dict]) -> tuple[float, str] | None:
        if len(runs) < 2:
            return None
        a, b = runs[-2], runs[-1]
        return (b["rss_mb"] - a["rss_mb"]) / (b["count"] - a["count"]), f"{a['count']} -> {b['count']}"

    this, other = slope(flown["this"]), slope(flown[base])
    if this is None:
        return []
    beside = f"{base}: {other[0]:.1f} MB ({other[1]})" if other else f"{base}: fewer than 2 sizes flown"
    return [Figure(f"RSS per added vehicle ({this[1]} vehicles)", this[0], "MB", beside,
                   f"<= {PER_VEHICLE_MB:g} MB", this[0] <= PER_VEHICLE_MB)]


def run() -> Result:
    """The benchmark with its defaults (python -m bench fleet_scale)."""
    return measure(SIZES, IDLE_S, FAST_COUNT, [])


def main(argv: list[str] | None = None) -> int:
    args_in = sys.argv[1:] if argv is None else argv
    extra = args_in[args_in.index("--") + 1:] if "--" in args_in else []
    own = args_in[:args_in.index("--")] if "--" in args_in else args_in
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default=",".join(map(str, SIZES)),
                   help=f"fleet sizes flown at --speedup 1 (default {','.join(map(str, SIZES))})")
    p.add_argument("--idle", type=float, default=IDLE_S,
                   help=f"wall s each fleet idles once ready (default {IDLE_S:g})")
    p.add_argument("--fast", type=int, default=FAST_COUNT,
                   help=f"vehicles of the --speedup {FAST_SPEEDUP} fleet, 0 for none (default {FAST_COUNT})")
    p.add_argument("--baseline", default=MAIN,
                   help=f"the commit flown beside this checkout, fleet after fleet (default {MAIN})")
    p.add_argument("--baseline-max", type=int, default=MAIN_MAX,
                   help=f"the largest fleet the baseline flies (default {MAIN_MAX})")
    args = p.parse_args(own)
    try:
        sizes = tuple(int(n) for n in args.sizes.split(","))
    except ValueError:
        p.error(f"--sizes {args.sizes!r}: expected whole numbers separated by commas")
    result = measure(sizes, args.idle, args.fast, extra, args.baseline, args.baseline_max)
    result.write()
    print_figures(result)
    for note in result.notes:
        print(f"  note: {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
