"""The sweep's figures as pictures: a heat map per figure over a 2-D grid, and the energy/arrival Pareto front."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from uvsitl.offline.plots import plt, save_png
from uvsitl.offline.sweep import COLUMNS, Axis

LABELS = {
    "arrival_p50_s": "arrival p50 (s)", "arrival_p95_s": "arrival p95 (s)", "overshoot_p95_m": "overshoot p95 (m)",
    "hold_error_p95_m": "hold error p95 (m)", "energy_p50_j": "energy p50 (J)", "energy_p95_j": "energy p95 (J)",
    "within_thrust_bounds": "share within thrust bounds", "failures": "runs never arrived",
}


def shown(value: Any) -> str:
    """A parameter value as a tick or a label writes it."""
    return f"{value:g}" if isinstance(value, float) else str(value)


def plot_heatmaps(rows: list[dict[str, Any]], axes: list[Axis], path: str | Path, title: str) -> None:
    """One heat map per table figure over the two axes of a 2-D grid (rows in sweep.cells' order), each cell
    annotated with its value (PNG)."""
    first, second = axes
    fig, panels = plt.subplots(2, 4, figsize=(18, 8))
    for ax, (column, _, _) in zip(panels.flat, COLUMNS, strict=True):
        grid = np.array([np.nan if r[column] is None else r[column] for r in rows], dtype=float)
        grid = grid.reshape(len(first.values), len(second.values))
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        fig.colorbar(image, ax=ax, shrink=0.85)
        middle = np.nanmean(grid) if np.isfinite(grid).any() else 0.0
        for (i, j), value in np.ndenumerate(grid):
            ax.text(j, i, "-" if np.isnan(value) else f"{value:.4g}", ha="center", va="center", fontsize=8,
                    color="white" if value < middle else "black")
        ax.set_xticks(range(len(second.values)), [shown(v) for v in second.values])
        ax.set_yticks(range(len(first.values)), [shown(v) for v in first.values])
        ax.set_xlabel(second.key)
        ax.set_ylabel(first.key)
        ax.set_title(LABELS[column])
    fig.suptitle(title)
    fig.tight_layout()
    save_png(fig, path)


def plot_pareto(rows: list[dict[str, Any]], front: list[int], reference: dict[str, Any], path: str | Path,
                title: str) -> None:
    """Energy p50 against arrival p50 of every cell, the non-dominated ones joined and labelled with their
    parameters, and the configuration without the grid (the paper's defaults unless --set says otherwise)
    marked (PNG)."""
    fig, ax = plt.subplots(figsize=(9, 6.5))
    points = [(r["arrival_p50_s"], r["energy_p50_j"]) for r in rows]
    finite = [p for p in points if None not in p]
    if finite:
        ax.scatter(*zip(*finite, strict=True), color="tab:gray", s=25, label="cells")
    best = sorted((points[i] for i in front), key=lambda p: p[0])
    if best:
        ax.plot(*zip(*best, strict=True), "o-", color="tab:red", label="Pareto front")
    for i in front:
        label = ", ".join(f"{k.split('.')[-1]}={shown(v)}" for k, v in rows[i]["params"].items())
        ax.annotate(label, points[i], textcoords="offset points", xytext=(5, 5), fontsize=7)
    if None not in (reference["arrival_p50_s"], reference["energy_p50_j"]):
        ax.scatter(reference["arrival_p50_s"], reference["energy_p50_j"], marker="*", s=250, color="tab:blue",
                   zorder=3, label="defaults (no grid)")
    ax.set_xlabel("arrival time p50 (s)")
    ax.set_ylabel("energy p50 (J)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    ax.set_title(title)
    fig.tight_layout()
    save_png(fig, path)
