"""What every benchmark shares: the machine it ran on, best-of timing, the result record and where its plot goes."""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import scipy
from matplotlib.figure import Figure as MplFigure


RESULTS = Path(__file__).parent / "results"


def machine() -> dict:
    """nproc, CPU model, load average and the Python/numpy/scipy versions of this run."""
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"nproc": os.cpu_count(), "cpu": model, "load_avg_1min": os.getloadavg()[0],
            "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__}


def seconds_per_call(fn: Callable[[], object], min_time_s: float = 0.2, repeat: int = 5,
                     clock: Callable[[], float] = time.process_time) -> float:
    """Best of repeat timings of fn (s per call), each batch running at least min_time_s.

    The default clock is this process's CPU time, so other processes sharing the cores (a test
    suite running alongside) slow the figure down much less than they would a wall clock.
    """
    number = 1
    while True:
        began = clock()
        for _ in range(number):
            fn()
        spent = clock() - began
        if spent >= min_time_s:
            break
        number *= 2 if spent <= 0 else max(2, int(min_time_s / spent * 1.2))
    best = spent / number
    for _ in range(repeat - 1):
        began = clock()
        for _ in range(number):
            fn()
        best = min(best, (clock() - began) / number)
    return best


@dataclass
class Figure:
    """One reported figure: its value against a baseline measured in the same run, and its target."""

    name: str
    value: float
    unit: str
    baseline: str
    target: str
    met: bool | None


@dataclass
class Result:
    """Everything one benchmark reports; written to bench/results/<name>.json."""

    name: str
    figures: list[Figure]
    details: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    elapsed_s: float = 0.0
    machine: dict = field(default_factory=machine)
    plot: str | None = None  # the PNG it drew, relative to the repository (bench/results/<name>.png)

    def write(self) -> Path:
        RESULTS.mkdir(parents=True, exist_ok=True)
        path = RESULTS / f"{self.name}.json"
        path.write_text(json.dumps(asdict(self), indent=2, default=float) + "\n", encoding="utf-8")
        return path


def save_plot(fig: MplFigure, name: str) -> str:
    """Write fig as bench/results/<name>.png, next to the JSON; returns that path relative to the repository."""
    from uvsitl.offline.plots import save_png  # pyplot: loaded only by the benchmarks that draw

    path = RESULTS / f"{name}.png"
    save_png(fig, path)
    return str(path.relative_to(RESULTS.parents[1]))


def print_figures(result: Result) -> None:
    """The benchmark's figures, one line each, as it finishes."""
    for f in result.figures:
        verdict = "" if f.met is None else ("  [met]" if f.met else "  [MISSED]")
        print(f"  {f.name}: {f.value:.4g} {f.unit} (baseline: {f.baseline}; target {f.target}){verdict}", flush=True)


def replace_readme_section(start: str, end: str, body: str) -> None:
    """Put body between bench/README.md's start and end markers (a README without them is left alone)."""
    path = Path(__file__).parent / "README.md"
    head, sep, rest = path.read_text(encoding="utf-8").partition(start)
    _, sep_end, tail = rest.partition(end)
    if sep and sep_end:
        path.write_text(head + start + "\n" + body + end + tail, encoding="utf-8")
