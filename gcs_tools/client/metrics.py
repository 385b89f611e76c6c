"""How well one depth step went, from its recorded telemetry: arrival time, overshoot, settled error, energy."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from gcs_tools.client.telemetry import TelemetrySeries


@dataclass(frozen=True)
class StepResult:
    """One flown step, times in vehicle seconds. travel_s: goal to arrival, the time after which the
    depth stays within tolerance_m of the goal (a settling time; None: not within it at the end);
    planned_s: the vehicle's planned travel time (None: it did not say); overshoot_m: furthest beyond the
    goal in the direction of travel; error_m: |depth - goal| at the end; energy_j: battery energy drawn."""

    label: str
    goal_m: float
    tolerance_m: float
    start_s: float
    end_s: float
    travel_s: float | None
    planned_s: float | None
    overshoot_m: float
    error_m: float
    energy_j: float | None

    @property
    def reached(self) -> bool:
        return self.travel_s is not None

    def to_dict(self) -> dict:
        """JSON-ready (NaN becomes None)."""
        fields = {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in asdict(self).items()}
        return {**fields, "reached": self.reached}


def overshoot_m(depths: np.ndarray, start_depth_m: float, goal_m: float) -> float:
    """Largest excursion past goal_m in the direction from start_depth_m (m, >= 0)."""
    if len(depths) == 0 or goal_m == start_depth_m:
        return 0.0
    direction = math.copysign(1.0, goal_m - start_depth_m)
    return max(0.0, float(np.max(direction * (depths - goal_m))))


def settled_at(times: np.ndarray, depths: np.ndarray, goal_m: float, tolerance_m: float) -> float | None:
    """The first time after which every depth stays within tolerance_m of goal_m (None if the last does not)."""
    inside = np.abs(depths - goal_m) <= tolerance_m
    if len(inside) == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return float(times[outside[-1] + 1] if len(outside) else times[0])


def step_result(series: TelemetrySeries, label: str, goal_m: float, tolerance_m: float, start_s: float,
                end_s: float, planned_s: float | None) -> StepResult:
    """Summarise the step flown between start_s and end_s (vehicle time) toward goal_m."""
    times, depths = series.window("depth_m", start_s, end_s)
    arrival_s = settled_at(times, depths, goal_m, tolerance_m)
    start_depth = series.value_at("depth_m", start_s)
    start_depth = float(depths[0]) if start_depth is None and len(depths) else start_depth
    end_depth = series.value_at("depth_m", end_s)
    _, energies = series.window("energy_j", start_s, end_s)
    e0 = series.value_at("energy_j", start_s)
    e0 = float(energies[0]) if e0 is None and len(energies) else e0
    e1 = series.value_at("energy_j", end_s)
    return StepResult(
        label=label, goal_m=goal_m, tolerance_m=tolerance_m, start_s=start_s, end_s=end_s,
        travel_s=None if arrival_s is None else arrival_s - start_s,
        planned_s=planned_s,
        overshoot_m=overshoot_m(depths, goal_m if start_depth is None else start_depth, goal_m),
        error_m=math.nan if end_depth is None else abs(end_depth - goal_m),
        energy_j=None if e0 is None or e1 is None else e1 - e0,
    )


def _cell(value: float | None, fmt: str) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, fmt)


def format_table(results: list[StepResult]) -> str:
    """A plain-text table of step results, one row per step."""
    header = ("step", "goal", "reached", "travel s", "planned s", "overshoot m", "error m", "energy J")
    rows = [(str(i), r.label, "yes" if r.reached else "NO", _cell(r.travel_s, ".2f"), _cell(r.planned_s, ".2f"),
             _cell(r.overshoot_m, ".3f"), _cell(r.error_m, ".3f"), _cell(r.energy_j, ".0f"))
            for i, r in enumerate(results, start=1)]
    widths = [max(len(row[c]) for row in [header, *rows]) for c in range(len(header))]
    lines = ["  ".join(cell.rjust(w) for cell, w in zip(row, widths)) for row in [header, *rows]]
    return "\n".join(lines)
