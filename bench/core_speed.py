"""The compiled numerical core against the commit before it and against its own plain-Python source.

simulate: one 12 m dive flown for 40 simulated s at 1 kHz (uvsitl.offline.simulate.simulate_dive), CPU time of
the call, best of REPEATS, in this checkout, in it with NUMBA_DISABLE_JIT=1 (the same source as plain
Python) and in a worktree of BASELINE (bench.baseline). Target: >= 20x faster than BASELINE.
montecarlo: `uvsitl montecarlo --target 12 --runs RUNS --json`, vehicle-steps per wall second as the
command reports them, here and at BASELINE (both on every core: threads here, the fork pool there), and
with NUMBA_DISABLE_JIT=1 on a few runs (plain Python is ~1000x slower). Targets: >= 1e7 and >= 2x BASELINE.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from bench.baseline import REPO, checkout, python_of, run_python
from bench.common import Figure, Result

BASELINE = "c382572"
REPEATS = 3
RUNS = 20000
PLAIN_RUNS = 2
SIMULATE = """
import json, time
from uvsitl.config import load_config
from uvsitl.offline.simulate import simulate_dive
config = load_config()
simulate_dive(config, 12.0, duration_s=1.0)
times = []
for _ in range({repeats}):
    began = time.process_time()
    simulate_dive(config, 12.0, duration_s=40.0)
    times.append(time.process_time() - began)
print(json.dumps(min(times)))
"""
MONTECARLO = """
import contextlib, io, json, sys
from uvsitl.cli import main
with contextlib.redirect_stdout(io.StringIO()) as out:
    main(["montecarlo", "--target", "12", "--runs", "{runs}", "--json"])
report = json.loads(out.getvalue())
print(json.dumps([report["vehicle_steps_per_s"], report.get("wall_s", report.get("elapsed_s"))]))
"""


def measure(python: str, cwd: Path, runs: int, **env: str) -> tuple[float, float, float]:
    """(simulate CPU s, Monte-Carlo vehicle-steps per wall s, its wall s) in one checkout."""
    dive = json.loads(run_python(python, SIMULATE.format(repeats=REPEATS), cwd, **env))
    run_python(python, MONTECARLO.format(runs=1), cwd, **env)  # warm-up: the compile cache
    rate, wall = json.loads(run_python(python, MONTECARLO.format(runs=runs), cwd, **env))
    return dive, rate, wall


def run(runs: int = RUNS) -> Result:
    began = time.perf_counter()
    base = checkout(BASELINE)
    new = measure(sys.executable, REPO, runs)
    old = measure(python_of(base), base, runs)
    plain = measure(sys.executable, REPO, PLAIN_RUNS, NUMBA_DISABLE_JIT="1")
    details = {
        "baseline": BASELINE, "runs": runs, "plain_python_runs": PLAIN_RUNS,
        "simulate_cpu_s": {"compiled": new[0], "baseline": old[0], "plain_python": plain[0]},
        "montecarlo_vehicle_steps_per_s": {"compiled": new[1], "baseline": old[1], "plain_python": plain[1]},
        "montecarlo_wall_s": {"compiled": new[2], "baseline": old[2], "plain_python": plain[2]},
    }
    speedup, over_plain = old[0] / new[0], plain[0] / new[0]
    figures = [
        Figure("simulate, 12 m dive 40 s at 1 kHz, speedup", speedup, "x", f"{BASELINE}: {old[0] * 1e3:.1f} ms CPU",
               ">= 20x", speedup >= 20.0),
        Figure("simulate, speedup over NUMBA_DISABLE_JIT=1", over_plain, "x",
               f"plain Python: {plain[0] * 1e3:.0f} ms CPU", "report", None),
        Figure(f"montecarlo --runs {runs}, vehicle-steps/s (wall)", new[1], "steps/s",
               f"{BASELINE}: {old[1]:.3g} steps/s", ">= 1e7", new[1] >= 1e7),
        Figure("montecarlo, wall rate / baseline's", new[1] / old[1], "x", f"{BASELINE}: {old[1]:.3g} steps/s",
               ">= 2x", new[1] / old[1] >= 2.0),
        Figure("montecarlo, rate / NUMBA_DISABLE_JIT=1's", new[1] / plain[1], "x",
               f"plain Python: {plain[1]:.3g} steps/s", "report", None),
    ]
    return Result("core_speed", figures, details, [], time.perf_counter() - began)


if __name__ == "__main__":
    from bench.common import print_figures

    result = run(int(sys.argv[1]) if len(sys.argv) > 1 else RUNS)
    print_figures(result)
    print(json.dumps(result.details, indent=2))
    result.write()
