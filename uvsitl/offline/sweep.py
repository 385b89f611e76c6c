"""A design sweep: a grid of configuration values, one Monte Carlo a cell, one table row a cell.

The grid is `--grid section.key=V1,V2,...` (any `--set` key, repeatable): the cells are every combination,
each the base configuration with the cell's values taken literally (uncertainty.a=0 is the nominal plant),
and validated as `--set` values are, so a bad key or value is the configuration's own one-line error.
A cell's row has the figures a control engineer ranks a design by; the Pareto front is that of energy
against arrival time (both p50, both to be made small).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

from uvsitl.config import Config, ConfigError
from uvsitl.offline.montecarlo import Outcomes, summarise

# the table's columns after the parameters: (column, summarise's figure, its percentile or None)
COLUMNS = (
    ("arrival_p50_s", "arrival_time_s", "p50"),
    ("arrival_p95_s", "arrival_time_s", "p95"),
    ("overshoot_p95_m", "overshoot_m", "p95"),
    ("hold_error_p95_m", "hold_error_m", "p95"),
    ("energy_p50_j", "energy_j", "p50"),
    ("energy_p95_j", "energy_j", "p95"),
    ("within_thrust_bounds", "within_thrust_bounds", None),
    ("failures", "not_arrived", None),
)


@dataclass(frozen=True)
class Axis:
    """One --grid: a `section.key`, the values it takes as typed by the configuration, and as written."""

    key: str
    values: tuple[Any, ...]
    texts: tuple[str, ...]


@dataclass(frozen=True)
class Cell:
    """One combination of the axes' values: params {key: value}, and the `--set` overrides that make it."""

    params: dict[str, Any]
    overrides: tuple[str, ...]


def parse_grid(items: list[str], base: Config) -> list[Axis]:
    """The axes of `KEY=V1,V2,...` items, each value checked against base as `--set KEY=V` is (ConfigError)."""
    axes: list[Axis] = []
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        texts = [v.strip() for v in raw.split(",")]
        if not sep or not key or not all(texts):
            raise ConfigError(f"--grid {item}: expected section.key=V1,V2,...")
        if any(a.key == key for a in axes):
            raise ConfigError(f"--grid {item}: {key} is already an axis of the grid")
        section, _, name = key.partition(".")
        values = tuple(base.with_overrides([f"{key}={text}"], option=f"--grid {item}")[section][name]
                       for text in texts)
        if len(set(values)) < len(values):
            raise ConfigError(f"--grid {item}: a value is repeated")
        axes.append(Axis(key, values, tuple(texts)))
    return axes


def cells(axes: list[Axis]) -> list[Cell]:
    """Every combination of the axes' values, the last axis varying fastest."""
    return [Cell({a.key: a.values[i] for a, i in zip(axes, combo, strict=True)},
                 tuple(f"{a.key}={a.texts[i]}" for a, i in zip(axes, combo, strict=True)))
            for combo in itertools.product(*(range(len(a.values)) for a in axes))]


def cell_config(base: Config, cell: Cell) -> Config:
    """base with the cell's values; a combination the configuration refuses (U2 above thrust.max...) names it."""
    return base.with_overrides(cell.overrides, option="--grid cell " + " ".join(cell.overrides))


def row(params: dict[str, Any], outcomes: Outcomes) -> dict[str, Any]:
    """One table row: the cell's parameters and its figures (COLUMNS; SI units, None where no run gives one).

    within_thrust_bounds is the share of runs whose thrust never reached a bound, failures the runs that never
    arrived within the tolerance; the others are percentiles over the runs (uvsitl.offline.montecarlo.Outcomes).
    """
    summary = summarise(outcomes)
    figures = {column: summary[name] if q is None else summary[name][q] for column, name, q in COLUMNS}
    return {"params": params, "runs": len(outcomes.energy_j), **figures}


def pareto_front(rows: list[dict[str, Any]]) -> list[int]:
    """Indices of the rows no other row beats on both energy_p50_j and arrival_p50_s (lower is better);
    a row without either figure (no run arrived) is on no front."""
    points = [(r["energy_p50_j"], r["arrival_p50_s"]) for r in rows]

    def beaten(i: int) -> bool:
        e, t = points[i]
        return any(oe <= e and ot <= t and (oe, ot) != (e, t) for oe, ot in points if None not in (oe, ot))

    return [i for i, p in enumerate(points) if None not in p and not beaten(i)]
