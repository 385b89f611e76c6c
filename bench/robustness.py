"""The robustness table: a Monte Carlo of every vehicle preset in every environment preset, for each controller:
the EET + SMC (the paper's), the EET + SMC with its integral surface, and ArduSub's depth controller with its own
trajectory shaping (controller.kind ardusub, the psc section's firmware defaults).

Each cell is a campaign (uvsitl.offline.campaign) of RUNS runs: the preset pair's configured plant (the environment's
current, seafloor and waves, a sea of its own each run; the thrusters as `thrusters.ideal` says, the T200s by
default) with the Eqs. 48-51 draws on top within the bounds `uvsitl montecarlo` uses, flying a dive of
min(DEPTH_M, bottom - 1 m) from the surface; the controller sees the true state (no sensor model); ArduSub's is
judged against the same EET plan (arrival over it, the hold from its planned arrival). The presets
are listed from config/vehicles and config/environments, so a new one joins the table by itself. One row a cell
goes to the JSON, the README's "Robustness" section (between its markers) and a plot. The figures are the
table's, without targets, but one: the paper's vehicle in the pool, SMC with the integral off, arrives within 15 %
of its plan at p95, as the SITL's calm dive is asked to end to end.
"""

from __future__ import annotations

import math
import time

import numpy as np

from bench.common import Figure, Result, replace_readme_section, save_plot
from uvsitl.offline.campaign import Campaign, chunks, fly_chunk, uncertainty_bound
from uvsitl.config import load_config, presets
from uvsitl.offline.montecarlo import Outcomes, summarise

RUNS = 128
DEPTH_M = 12.0  # m, the dive, or 1 m above a shallower floor
SEED = 0
CONTROLLERS = {"EET + SMC": ["controller.integral=false"], "EET + SMC integral": ["controller.integral=true"],
               "ArduSub": ["controller.kind=ardusub"]}  # the table's controllers: their overrides
SANITY = ("paper", "pool", "EET + SMC", 1.15)  # vehicle, environment, controller, arrival / plan p95 at most this
README_START, README_END = "<!-- robustness -->", "<!-- /robustness -->"
COLUMNS = ("vehicle", "environment", "controller", "dive (m)", "arrival/plan p50", "arrival/plan p95",
           "overshoot p95 (m)", "hold RMS p95 (m)", "energy p50 (J)", "within thrust bounds (%)")


def cell(vehicle: str, environment: str, controller: str) -> dict:
    """One row of the table: the campaign of this preset pair with this controller (CONTROLLERS), flown here."""
    config = load_config(vehicle=vehicle, environment=environment, overrides=CONTROLLERS[controller])
    config = config.with_overrides([f"uncertainty.a={uncertainty_bound(config)!r}"])
    target = min(DEPTH_M, config["environment"]["bottom_depth"] - 1.0)
    campaign = Campaign(config, target, 0.0, SEED, config["thrusters"]["ideal"])
    outcomes = Outcomes.from_array(np.concatenate([fly_chunk(c) for c in chunks(campaign, RUNS)]))
    s = summarise(outcomes, campaign.trajectory().t_end)
    return {"vehicle": vehicle, "environment": environment, "controller": controller, "target_m": target,
            "runs": RUNS, "planned_arrival_s": campaign.trajectory().t_end,
            "arrival_over_plan_p50": s["arrival_over_plan"]["p50"],
            "arrival_over_plan_p95": s["arrival_over_plan"]["p95"], "overshoot_p95_m": s["overshoot_m"]["p95"],
            "hold_rms_p95_m": s["hold_rms_m"]["p95"], "energy_p50_j": s["energy_j"]["p50"],
            "within_thrust_bounds_pct": 100.0 * s["within_thrust_bounds"], "not_arrived": s["not_arrived"]}


def markdown(rows: list[dict]) -> str:
    """The rows as a Markdown table (COLUMNS; '-' where no run gives a figure)."""
    def number(x: float | None, digits: str) -> str:
        return "-" if x is None else format(x, digits)

    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        cells = (r["vehicle"], r["environment"], r["controller"], f"{r['target_m']:g}",
                 number(r["arrival_over_plan_p50"], ".3f"), number(r["arrival_over_plan_p95"], ".3f"),
                 number(r["overshoot_p95_m"], ".3g"), number(r["hold_rms_p95_m"], ".3g"),
                 number(r["energy_p50_j"], ".4g"), f"{r['within_thrust_bounds_pct']:.0f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def update_readme(rows: list[dict], seconds: float) -> None:
    """Replace bench/README.md's robustness section (between its markers) with this run's table."""
    replace_readme_section(README_START, README_END, f"Run of {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
                           f"{RUNS} runs a row, {seconds:.0f} s:\n\n{markdown(rows)}\n")


def plot(rows: list[dict]) -> str:
    """Grouped bars per preset pair, a bar per controller: hold RMS p95 (log scale) and arrival / plan p95."""
    from matplotlib.figure import Figure as MplFigure

    pairs = list(dict.fromkeys((r["vehicle"], r["environment"]) for r in rows))
    by = {(r["vehicle"], r["environment"], r["controller"]): r for r in rows}
    x, width = np.arange(len(pairs)), 0.8 / len(CONTROLLERS)
    fig = MplFigure(figsize=(12, 7))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, key, ylabel in ((axes[0], "hold_rms_p95_m", "hold RMS p95 (m)"),
                            (axes[1], "arrival_over_plan_p95", "arrival / plan p95")):
        for n, controller in enumerate(CONTROLLERS):
            values = [by[(v, e, controller)][key] for v, e in pairs]
            ax.bar(x + (n - (len(CONTROLLERS) - 1) / 2) * width, [math.nan if y is None else y for y in values],
                   width, label=controller)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_yscale("log")
    axes[0].legend()
    axes[1].axhline(1.0, color="k", lw=0.8)
    axes[1].set_xticks(x, [f"{v}\n{e}" for v, e in pairs])
    fig.suptitle(f"Robustness: {RUNS} runs a bar, Eqs. 48-51 draws in each preset pair's plant")
    fig.tight_layout()
    return save_plot(fig, "robustness")


def geometric_ratio(rows: list[dict], key: str, over: str, under: str) -> float:
    """The geometric mean over the preset pairs of key's ratio of controller over to controller under (nan: none)."""
    by = {(r["vehicle"], r["environment"], r["controller"]): r[key] for r in rows}
    ratios = [by[(v, e, over)] / by[(v, e, under)] for v, e, c in by
              if c == under and by.get((v, e, over)) and by[(v, e, under)]]
    return math.exp(float(np.mean(np.log(ratios)))) if ratios else math.nan


def run() -> Result:
    began = time.perf_counter()
    grid = [(v, e, c) for v in presets("vehicle") for e in presets("environment") for c in CONTROLLERS]
    rows = []
    for n, (vehicle, environment, controller) in enumerate(grid, 1):
        rows.append(cell(vehicle, environment, controller))
        hold = rows[-1]["hold_rms_p95_m"]
        print(f"  [{n}/{len(grid)}] {vehicle} in {environment}, {controller}: hold RMS p95 "
              f"{'-' if hold is None else format(hold, '.3g')} m", flush=True)
    seconds = time.perf_counter() - began
    update_readme(rows, seconds)
    sanity = next(r for r in rows if (r["vehicle"], r["environment"], r["controller"]) == SANITY[:3])
    ratio = sanity["arrival_over_plan_p95"]
    figures = [Figure("paper in the pool, EET + SMC: arrival / plan p95", math.nan if ratio is None else ratio,
                      "-", "its own plan", f"<= {SANITY[3]:g}", ratio is not None and ratio <= SANITY[3])]
    worst = max(rows, key=lambda r: -math.inf if r["hold_rms_p95_m"] is None else r["hold_rms_p95_m"])
    figures += [Figure(f"worst hold RMS p95 ({worst['vehicle']} / {worst['environment']} / {worst['controller']})",
                       worst["hold_rms_p95_m"] or math.nan, "m", "the table", "-", None),
                Figure("hold RMS p95, SMC integral on / off (geometric mean over the preset pairs)",
                       geometric_ratio(rows, "hold_rms_p95_m", "EET + SMC integral", "EET + SMC"), "x",
                       "integral off", "-", None),
                Figure("hold RMS p95, ArduSub / EET + SMC (geometric mean over the preset pairs)",
                       geometric_ratio(rows, "hold_rms_p95_m", "ArduSub", "EET + SMC"), "x", "EET + SMC", "-", None),
                Figure("energy p50, ArduSub / EET + SMC (geometric mean over the preset pairs)",
                       geometric_ratio(rows, "energy_p50_j", "ArduSub", "EET + SMC"), "x", "EET + SMC", "-", None)]
    notes = [f"{r['vehicle']} in {r['environment']}, {r['controller']}: {r['not_arrived']} of {RUNS} runs never arrived"
             for r in rows if r["not_arrived"] and r["controller"] != "EET + SMC integral"]
    return Result("robustness", figures, {"rows": rows, "runs_per_row": RUNS}, notes, time.perf_counter() - began,
                  plot=plot(rows))
