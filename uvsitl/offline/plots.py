"""Plots a person would rather see than read: a run in the paper's Fig. 4-7 layout, and planner comparisons."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from uvsitl.offline.simulate import SimResult  # noqa: E402


def save_png(fig: plt.Figure, path: str | Path) -> None:
    """Write fig as a PNG (its directory made if missing) and free it: every plot of uvsitl and bench/."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_run(result: SimResult, path: str | Path, title: str = "") -> None:
    """Force, acceleration, velocity and depth, designed against actual, with their errors (PNG); for ArduSub's
    controller its own shaped path is the designed one, and it has no designed thrust."""
    r = result
    designed_u = r.trajectory.designed_thrust(r.t) if r.controller == "smc" else np.full_like(r.t, np.nan)
    rows = (
        ("thrust U (N)", r.thrust, designed_u, "U - U_design (N)"),
        ("acceleration (m/s²)", r.a, r.a_d, "a - a_d (mm/s²)"),
        ("velocity (m/s)", r.v, r.v_d, "v - v_d (mm/s)"),
        ("depth (m)", r.z, r.z_d, "z - z_d (mm)"),
    )
    fig, axes = plt.subplots(4, 2, figsize=(11, 10), sharex=True)
    for i, (label, actual, designed, err_label) in enumerate(rows):
        axes[i, 0].plot(r.t, designed, "--", color="tab:gray", label="designed")
        axes[i, 0].plot(r.t, actual, color="tab:blue", lw=1, label="actual")
        axes[i, 0].set_ylabel(label)
        scale = 1.0 if i == 0 else 1000.0
        axes[i, 1].plot(r.t, (actual - designed) * scale, color="tab:red", lw=1)
        axes[i, 1].set_ylabel(err_label)
        for ax in axes[i]:
            ax.grid(alpha=0.3)
            ax.axvline(r.trajectory.t_end, color="tab:green", lw=0.8, ls=":")
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[3, 0].invert_yaxis()
    for ax in axes[3]:
        ax.set_xlabel("time (s)")
    who = f"plan {r.trajectory.plan}" if r.controller == "smc" else "ArduSub's depth controller (GUIDED)"
    fig.suptitle(title or f"dive to {r.trajectory.z_target:g} m, {who}")
    fig.tight_layout()
    save_png(fig, path)


def plot_compare(results: dict[str, SimResult], path: str | Path) -> None:
    """Depth, velocity, thrust and cumulative energy of several planners flying the same dive (PNG)."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for name, r in results.items():
        axes[0, 0].plot(r.t, r.z, label=name)
        axes[0, 1].plot(r.t, r.v, label=name)
        axes[1, 0].plot(r.t, r.thrust, lw=1, label=name)
        axes[1, 1].plot(r.t, r.energy_j / 1000.0, label=name)
    for ax, label in zip(axes.flat, ("depth (m)", "velocity (m/s)", "thrust (N)", "energy (kJ)"), strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0, 0].invert_yaxis()
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    fig.tight_layout()
    save_png(fig, path)
