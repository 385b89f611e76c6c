"""The Foxglove layout of a dive: the paper's Figs. 4-7 as four plots against vehicle time (depth and its
reference, thrust and its bounds, the sliding variable and +-phi, energy) and the state as a table.

Built with foxglove-sdk's layout types on the topics of gcs_tools.logs.foxglove_topics, so it fits a live
`uvsitl run --foxglove`, `uvgcs monitor --foxglove` and any MCAP of theirs (`uvsitl foxglove-layout`).
"""

from __future__ import annotations

import foxglove.layouts as fl

from gcs_tools.logs.foxglove_topics import STATE

# (title, y label, [(field path under /vehicle/state, legend label, line style)])
FIGURES: tuple[tuple[str, str, list[tuple[str, str, str]]], ...] = (
    ("Fig. 4  depth", "depth z (m, down)", [("depth_m", "z", "solid"), ("z_d_m", "z_d (reference)", "dashed")]),
    ("Fig. 5  thrust", "thrust U (N, down)", [("thrust_n", "U", "solid"), ("thrust_max_n", "U max", "dotted"),
                                              ("thrust_min_n", "U min", "dotted")]),
    ("Fig. 6  sliding variable", "s (m/s)", [("s_mps", "s", "solid"), ("phi_mps", "+phi", "dotted"),
                                             ("phi_mps.@negative", "-phi", "dotted")]),
    ("Fig. 7  energy", "energy (J)", [("energy_j", "energy drawn", "solid")]),
)


def _plot(title: str, y_label: str, series: list[tuple[str, str, str]]) -> fl.PlotPanel:
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{STATE}.{path}", label=label, line_style=style)
               for path, label, style in series],
        x_axis_val="custom", x_axis_path=fl.PlotXAxisPath(value=f"{STATE}.time_s"), time_range="all",
        x_axis_label="time (s since boot)", y_axis_label=y_label, show_legend=True))


def layout() -> fl.Layout:
    """Four plots in a 2x2 grid beside the /vehicle/state table."""
    plots = [_plot(*figure) for figure in FIGURES]
    grid = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(content=fl.SplitContainer(direction="row", items=[fl.SplitItem(content=p) for p in row]))
        for row in (plots[:2], plots[2:])])
    table = fl.TablePanel(title="state", config=fl.TableConfig(topic_path=STATE))
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=grid), fl.SplitItem(proportion=1, content=table)]))


def layout_json() -> str:
    """The layout as the JSON Foxglove imports (Layouts > Import from file)."""
    return layout().to_json()
