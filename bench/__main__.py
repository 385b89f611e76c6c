"""Run every benchmark (or those named), write bench/results/<name>.json and print one table.

Usage: python -m bench [NAME ...]
"""

from __future__ import annotations

import importlib
import sys
import time

from bench.common import Result, machine, print_figures

BENCHMARKS = ("planner_speed", "energy_optimum", "montecarlo_speed", "firmware_tick", "sitl_speed",
              "realtime_quality", "link_latency")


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
    results = []
    for name in names:
        print(f"{name} ...", flush=True)
        result = importlib.import_module(f"bench.{name}").run()
        print_figures(result)
        for note in result.notes:
            print(f"  note: {note}")
        print(f"  -> {result.write()} ({result.elapsed_s:.1f} s)", flush=True)
        results.append(result)
    print()
    print(table(results))
    print(f"\n{len(results)} benchmarks in {time.perf_counter() - began:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
