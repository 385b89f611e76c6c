"""Sweep the design over a grid of configuration values, a Monte Carlo of the same dive in every cell.

`--grid section.key=V1,V2,...` (any `--set` key, repeatable) spans the cells; each cell is `uvsitl montecarlo`
with those values set (the same seed, so the same plants), and gives one table row: arrival p50/p95,
overshoot p95, hold error p95, energy p50/p95, the share of runs within the thrust bounds, the runs that
never arrived. Every cell's chunks go to the engine at once (--scheduler: Dask), so a cluster stays busy;
with --out DIR the table is written as sweep.csv and sweep.json beside the figures (a heat map per figure
for a 2-D grid, the energy/arrival Pareto front) and the finished chunks, and the same command resumes.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path
from typing import Any

from uvsitl.cli.campaign import add_campaign_arguments, campaign_config, fly_campaign
from uvsitl.cli.options import print_json
from uvsitl.config import Config
from uvsitl.offline.campaign import Campaign, chunks, code_digest
from uvsitl.offline.sweep import COLUMNS, Axis, cell_config, cells, pareto_front, parse_grid, row


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_campaign_arguments(p)
    p.add_argument("--grid", action="append", required=True, metavar="KEY=V1,V2,...",
                   help="an axis of the grid: a --set key and its values, e.g. controller.lambda=1,2,4 (repeatable)")


def run(args: argparse.Namespace, config: Config) -> int:
    base = campaign_config(args, config)
    axes = parse_grid(args.grid, base)
    grid = cells(axes)
    ideal = args.thrusters == "ideal"
    campaigns = [Campaign(cell_config(base, cell), args.target, args.start, args.seed, ideal) for cell in grid]
    reference = Campaign(base, args.target, args.start, args.seed, ideal)
    for campaign in (*campaigns, reference):
        campaign.trajectory()  # a cell that cannot be planned is an error now, not on a worker
    code = code_digest()
    plans = [chunks(c, args.runs, args.chunk_runs, code) for c in (*campaigns, reference)]
    began = time.perf_counter()
    flown = fly_campaign(args, [chunk for todo in plans for chunk in todo])
    elapsed = time.perf_counter() - began
    rows = [row(cell.params, flown.outcomes(todo)) for cell, todo in zip(grid, plans[:-1], strict=True)]
    report = {
        "runs": args.runs, "seed": args.seed, "target_m": args.target, "start_m": args.start,
        "uncertainty": base["uncertainty"]["a"], "disturbance_n": base["uncertainty"]["disturbance"],
        "thrusters": args.thrusters, "grid": {a.key: list(a.values) for a in axes}, "cells": rows,
        "reference": row({}, flown.outcomes(plans[-1])), "pareto_front": pareto_front(rows),
        "scheduler": args.scheduler or "in-process", "flown_runs": flown.flown_runs, "kept_runs": flown.kept_runs,
        "wall_s": elapsed,
    }
    if args.out:
        write_outputs(report, axes, Path(args.out))
    if args.json:
        print_json(report)
    else:
        print_table(report, axes)
    return 0


def write_outputs(report: dict[str, Any], axes: list[Axis], out: Path) -> None:
    """sweep.csv (a row a cell), sweep.json (the report), pareto.png and, for a 2-D grid, heatmaps.png."""
    from uvsitl.offline.sweep_plots import plot_heatmaps, plot_pareto

    out.mkdir(parents=True, exist_ok=True)
    with open(out / "sweep.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow([*(a.key for a in axes), "runs", *(column for column, _, _ in COLUMNS)])
        for r in report["cells"]:
            writer.writerow([*r["params"].values(), r["runs"],
                             *("" if r[column] is None else r[column] for column, _, _ in COLUMNS)])
    (out / "sweep.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    title = f"{report['runs']} dives to {report['target_m']:g} m a cell, seed {report['seed']}"
    plot_pareto(report["cells"], report["pareto_front"], report["reference"], out / "pareto.png", title)
    if len(axes) == 2:
        plot_heatmaps(report["cells"], axes, out / "heatmaps.png", title)


def print_table(report: dict[str, Any], axes: list[Axis]) -> None:
    """The table on stdout, a row a cell, the Pareto cells starred."""
    names = [*(a.key for a in axes), *(column for column, _, _ in COLUMNS)]
    widths = [max(len(n), 10) for n in names]
    print(f"{len(report['cells'])} cells of {report['runs']} dives to {report['target_m']:g} m, seed {report['seed']}"
          f" ({report['scheduler']}, {report['wall_s']:.1f} s, {report['kept_runs']} runs kept from before)")
    print("  ".join(n.rjust(w) for n, w in zip(names, widths, strict=True)))
    for i, r in enumerate(report["cells"]):
        values = [*r["params"].values(), *(r[column] for column, _, _ in COLUMNS)]
        text = ["-" if v is None else f"{v:.5g}" if isinstance(v, float) else str(v) for v in values]
        star = " *" if i in report["pareto_front"] else ""
        print("  ".join(t.rjust(w) for t, w in zip(text, widths, strict=True)) + star)
    print("* on the energy/arrival Pareto front")
