"""A PNG of the Foxglove layout's four plots (the paper's Figs. 4-7) drawn from a run's MCAP with matplotlib.

Foxglove itself cannot be run everywhere (headless CI, no network); this draws the same series the layout
names (gcs_tools.logs.foxglove_layout.FIGURES) from the /vehicle/state messages, so a report or a doc can show
a dive as the layout shows it. `python -m gcs_tools.logs.layout_preview RUN.mcap OUT.png`.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mcap.reader import make_reader

from gcs_tools.errors import GcsError
from gcs_tools.logs.foxglove_layout import FIGURES
from gcs_tools.logs.foxglove_topics import STATE

NEGATIVE = ".@negative"  # the layout's message-path modifier for -x


def read_states(mcap_path: str | Path) -> list[dict]:
    """Every /vehicle/state message of an MCAP file, in order; GcsError when it cannot be read or has none."""
    try:
        with open(mcap_path, "rb") as f:
            states = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=[STATE])]
    except OSError as exc:
        raise GcsError(f"{mcap_path}: {exc.strerror}") from None
    except Exception as exc:  # noqa: BLE001 - mcap raises assorted errors on a file that is not MCAP
        raise GcsError(f"{mcap_path}: not a readable MCAP file ({exc})") from None
    if not states:
        raise GcsError(f"{mcap_path}: no {STATE} messages")
    return states


def series_values(states: list[dict], path: str) -> list[float]:
    """The values of a layout series path (a state field, optionally negated) per state; nan where null."""
    field, negate = (path[:-len(NEGATIVE)], True) if path.endswith(NEGATIVE) else (path, False)
    values = [s.get(field) for s in states]
    return [math.nan if v is None else (-v if negate else v) for v in values]


def preview_png(mcap_path: str | Path, png_path: str | Path) -> Path:
    """Draw the layout's four plots from mcap_path into png_path (parent folders made); returns the path."""
    states = read_states(mcap_path)
    times = [s["time_s"] for s in states]
    fig = Figure(figsize=(11, 7))
    FigureCanvasAgg(fig)
    for ax, (title, y_label, series) in zip(fig.subplots(2, 2).flat, FIGURES, strict=True):
        for path, label, style in series:
            ax.plot(times, series_values(states, path), linestyle=style, label=label)
        ax.set(title=title, xlabel="time (s since boot)", ylabel=y_label)
        ax.legend()
        ax.grid(alpha=0.3)
    fig.suptitle(f"The Foxglove layout's plots from {STATE} of {Path(mcap_path).name} (matplotlib, not Foxglove)")
    fig.tight_layout()
    out = Path(png_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    return out


def main(argv: list[str] | None = None) -> int:
    """`python -m gcs_tools.logs.layout_preview RUN.mcap OUT.png`: 0, or 2 with a one-line reason."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m gcs_tools.logs.layout_preview RUN.mcap OUT.png", file=sys.stderr)
        return 2
    try:
        print(preview_png(*args))
    except (GcsError, OSError) as exc:
        print(f"layout_preview: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
