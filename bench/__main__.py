"""Run every benchmark (or those named), write bench/results/<name>.json and print one table.

Usage: python -m bench [NAME ...]
"""

from __future__ import annotations

import importlib
import sys
import time

from bench.common import Result, machine, print_figures, replace_readme_section

BENCHMARKS = ("planner_speed", "energy_optimum", "core_speed", "montecarlo_speed", "dask_scaling", "firmware_tick",
              "sitl_speed", "controller_speed", "startup", "realtime_quality", "link_latency", "load", "zenoh_latency", "zenoh_loop_rate",
              "zenoh_mavlink", "fleet_scale", "foxglove_loop_rate", "robustness")
README_START, README_END = "<!-- last-numbers -->", "<!-- /last-numbers -->"


def table(results: list[Result]) -> str:
    """One row per figure: benchmark, figure, value, target, verdict."""
    rows = [("benchmark", "figure", "value", "target", "")]
    for r in results:
        for f in r.figures:
            verdict = "" if f.met is None else ("met" if f.met else "MISSED")
            rows.append((r.name, f.name, f"{f.value:.4g} {f.unit}", f.target, verdict))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip() for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def update_readme(results: list[Result], m: dict, seconds: float) -> None:
    """Replace the README's last-numbers section with this run's table and machine."""
    block = (f"Run of {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {seconds:.0f} s, on "
             f"{m['nproc']} CPUs ({m['cpu']}), Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, "
             f"load average {m['load_avg_1min']:.2f} at the start:\n\n```\n{table(results)}\n```\n")
    notes = [f"- {r.name}: {note}" for r in results for note in r.notes]
    if notes:
        block += "\nNotes:\n" + "\n".join(notes) + "\n"
    replace_readme_section(README_START, README_END, block)


def main(argv: list[str]) -> int:
    names = argv or list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        print(f"bench: unknown benchmark {unknown[0]!r} (one of {', '.join(BENCHMARKS)})", file=sys.stderr)
        return 2
    m = machine()
    print(f"machine: {m['nproc']} CPUs, {m['cpu']}, Python {m['python']}, numpy {m['numpy']}, "
          f"load average {m['load_avg_1min']:.2f}", flush=True)
    began = time.perf_counter()
    results, failed = [], []
    for name in names:
        print(f"{name} ...", flush=True)
        try:
            result = importlib.import_module(f"bench.{name}").run()
        except Exception as exc:  # one broken benchmark must not hide the others' figures
            message = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
            print(f"  FAILED: {type(exc).__name__}: {message}", flush=True)
            failed.append(name)
            continue
        print_figures(result)
        for note in result.notes:
            print(f"  note: {note}")
        print(f"  -> {result.write()} ({result.elapsed_s:.1f} s)", flush=True)
        if result.plot:
            print(f"  plot: {result.plot}", flush=True)
        results.append(result)
    print()
    print(table(results))
    seconds = time.perf_counter() - began
    print(f"\n{len(results)} benchmarks in {seconds:.0f} s" + (f"; FAILED: {', '.join(failed)}" if failed else ""))
    if list(names) == list(BENCHMARKS) and not failed:
        update_readme(results, m, seconds)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
