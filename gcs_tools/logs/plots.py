"""One PNG of a dive: depth vs reference vs goal, velocity and thrust against vehicle time (matplotlib Agg)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from gcs_tools.client.telemetry import TelemetrySeries
from gcs_tools.errors import GcsError


def plot_dive(series: TelemetrySeries, path: str | Path, title: str = "dive") -> Path:
    """Write the three-panel dive plot to path (parent folders created); returns the path.

    The format follows the suffix (.png, .svg, .pdf); GcsError when it cannot be written.
    """
    fig = Figure(figsize=(9, 8), constrained_layout=True)
    FigureCanvasAgg(fig)
    depth_ax, vel_ax, thrust_ax = fig.subplots(3, 1, sharex=True)
    depth_ax.plot(series.times("depth_m"), series.values("depth_m"), label="depth")
    if len(series.times("reference_m")):
        depth_ax.plot(series.times("reference_m"), series.values("reference_m"), "--", label="planned reference")
    if len(series.times("goal_m")):  # each goal holds until the next one, the last to the end of the data
        t_end = max(series.times("goal_m")[-1], *series.times("depth_m")[-1:])
        depth_ax.step([*series.times("goal_m"), t_end], [*series.values("goal_m"), series.values("goal_m")[-1]],
                      ":", where="post", label="goal")
    depth_ax.invert_yaxis()
    depth_ax.set_ylabel("depth (m)")
    depth_ax.set_title(title)
    depth_ax.legend(loc="best")
    vel_ax.plot(series.times("velocity_mps"), series.values("velocity_mps"), color="tab:green")
    vel_ax.set_ylabel("velocity (m/s, down +)")
    thrust_ax.plot(series.times("thrust_n"), series.values("thrust_n"), color="tab:red")
    thrust_ax.set_ylabel("thrust (N, down +)")
    thrust_ax.set_xlabel("vehicle time (s)")
    for ax in (depth_ax, vel_ax, thrust_ax):
        ax.grid(True, alpha=0.3)
    out = Path(path)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=100)
    except (OSError, ValueError) as exc:
        raise GcsError(f"cannot write plot {out}: {getattr(exc, 'strerror', None) or exc}") from None
    return out
