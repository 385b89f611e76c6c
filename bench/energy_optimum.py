"""Energy against the true optimum: a numerical minimum-energy control of the same dive is the bound.

The bound is uvsitl.offline.min_energy: the minimum-energy descent of the same plant, thrust bounds, power curve
and hotel load within the same time budget, by direct multiple shooting with SLSQP, warm-started from
the plan it is compared with.

Compared, for each depth: the paper's EET (U2 = 46 N) and the time-optimal plan against the bound
for the paper's EET arrival time; the EET with the energy-optimal U2 (firmware_sim.control.design) and the
eet-boost planner (the configured boost, then the EET at that U2) each against the bound for its own
(later) arrival time. Each plan's energy is its designed thrust over its segments plus the hotel load
until arrival (firmware_sim.control.energy.plan_energy_j). Also, to show what is left: the same optimisation
restricted to 4 constant-thrust pieces; the boost that is best for each dive (design.optimal_boost)
against the configured one; the eet-boost with U2 (and its boost) tuned for the dive (depth-aware U2),
and, where the optimal-U2 EET misses, that EET with U2 tuned for the dive; CPU time per eet-boost plan.
The plot (bench/results/energy_optimum.png): the ratios against depth, and the thrust of the hard 2 m dive.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from matplotlib.figure import Figure as MplFigure
from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter
from scipy.optimize import minimize_scalar

from bench.common import Figure, Result, save_plot, seconds_per_call
from firmware_sim.control.energy import PowerModel, plan_energy_j
from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.control.planner import plan
from firmware_sim.control.trajectory import Trajectory
from uvsitl.config import load_config
from uvsitl.offline.min_energy import PIECES, Bound, min_energy

DEPTHS_M = (2.0, 5.0, 12.0, 30.0)
PLAN_TIMING_DEPTHS_M = (2.0, 12.0)  # Plan II and Plan I, as bench/planner_speed
TARGET_RATIO = 1.05
HARD_DEPTH_M = 2.0  # the shortest dive: mostly acceleration at U2, where the EET is furthest from the bound
EXCESS_TICKS_PCT = (0.01, 0.1, 1.0, 10.0, 100.0, 200.0, 400.0)  # 1.0001x ... 2x, 3x, 5x
EXCESS_FLOOR_PCT = 0.01  # the ratio axis is logarithmic in the excess: within 0.01 % (or below) is drawn at 0.01 %


def _depth_tuned(depth: float, vehicle: VehicleModel, thrust: ThrustConfig, power: PowerModel,
                 trajectory: Callable[[ThrustConfig], Trajectory]) -> dict:
    """The plan (trajectory(thrust with that U2)) whose U2 minimises this dive's energy (not the cruise's
    energy per metre), against the bound for its arrival time."""
    def energy(u2: float) -> float:
        return plan_energy_j(trajectory(replace(thrust, u2_n=u2)), power)

    best = minimize_scalar(energy, bounds=(vehicle.N + 1e-3 * (thrust.max_n - vehicle.N), thrust.max_n),
                           method="bounded", options={"xatol": 1e-3})
    traj = trajectory(replace(thrust, u2_n=float(best.x)))
    bound = min_energy(depth, traj.duration, traj, vehicle, thrust, power)
    return {"U2_n": float(best.x), "arrival_s": traj.duration, "energy_j": float(best.fun),
            "ratio_to_bound": float(best.fun) / bound.energy_j, "bound": bound.__dict__}


def _excess_axis(ax) -> None:
    """A log axis of the excess over the bound (%), labelled as the ratio itself (1.001x ... 2x, 3x, 5x)."""
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(FixedLocator(EXCESS_TICKS_PCT))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda pct, _: f"{1.0 + pct / 100.0:g}x"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def _thrust_steps(starts_s: np.ndarray, thrusts_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The corners of a piecewise-constant thrust (N): piece k runs from starts_s[k] to starts_s[k + 1]."""
    return np.repeat(starts_s, 2)[1:-1], np.repeat(thrusts_n, 2)


def plot_energy(depths_m: tuple[float, ...], ratios: dict[str, list[float]],
                hard: dict[str, tuple[Trajectory, float, Bound]]) -> MplFigure:
    """(a) each planner's energy over the bound against depth, with the target; (b) the hard dive's thrust:
    each plan of hard (labelled as in ratios; its trajectory and energy in J) by its segments, beside the
    minimum-energy control for its arrival time (the bound's pieces, drawn wider first: bounds may coincide)."""
    fig = MplFigure(figsize=(12.5, 6.4), layout="constrained")
    ratio_ax, thrust_ax = fig.subplots(1, 2)
    colors = {}
    for label, values in ratios.items():
        line, = ratio_ax.plot(depths_m, [max((r - 1.0) * 100.0, EXCESS_FLOOR_PCT) for r in values], "o-", label=label)
        colors[label] = line.get_color()
    ratio_ax.axhline((TARGET_RATIO - 1.0) * 100.0, color="k", ls="--", lw=1, label=f"target {TARGET_RATIO:g}x")
    ratio_ax.set_xscale("log")
    ratio_ax.set_xticks(depths_m, [f"{d:g}" for d in depths_m])
    ratio_ax.xaxis.set_minor_formatter(NullFormatter())
    _excess_axis(ratio_ax)
    ratio_ax.set(xlabel="dive depth (m)", ylabel="energy / minimum energy (log of the excess)",
                 title="(a) energy against the numerical minimum for the same arrival time")
    for i, (label, (traj, energy_j, bound)) in enumerate(hard.items()):
        color = colors[label]
        moving = [s for s in traj.segments if s.kind != "hold"]
        starts = np.array([s.t_start for s in moving] + [traj.t_end]) - traj.t_start
        thrust_ax.plot(*_thrust_steps(starts, np.array([s.thrust_n for s in moving])), color=color,
                       label=f"{label}: arrives at {traj.duration:.1f} s, {energy_j:.0f} J")
        bound_starts = np.concatenate(([0.0], np.cumsum(bound.durations_s)))
        thrust_ax.plot(*_thrust_steps(bound_starts, np.array(bound.thrusts_n)), color=color, ls="--",
                       lw=1.5 + 2.0 * (len(hard) - 1 - i), alpha=0.6,
                       label=f"minimum within {bound.budget_s:.1f} s: arrives at {bound.arrival_s:.1f} s, "
                             f"{bound.energy_j:.0f} J")
    thrust_ax.set(xlabel="time (s)", ylabel="thrust U (N)",
                  title=f"(b) thrust of the {HARD_DEPTH_M:g} m dive: plans against the minimum")
    for ax in (ratio_ax, thrust_ax):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12))
    return fig


def _plan_us(depth: float, vehicle: VehicleModel, thrust: ThrustConfig, cfg: PlannerConfig) -> float:
    """CPU microseconds per plan of the dive 0 -> depth (best of repeats)."""
    return 1e6 * seconds_per_call(lambda: plan(0.0, 0.0, depth, vehicle, thrust, cfg), min_time_s=0.1, repeat=3)


def run() -> Result:
    from firmware_sim.control.design import (  # the design tool: fail loudly if missing
        optimal_boost,
        optimal_cruise_thrust,
    )

    began = time.perf_counter()
    config = load_config()
    vehicle, thrust, power, planner = config.vehicle(), config.thrust(), config.power(), config.planner()
    eet_cfg = replace(planner, kind="eet")
    fast_cfg = replace(planner, kind="time-optimal")
    boost_cfg = replace(planner, kind="eet-boost")
    best_u2 = optimal_cruise_thrust(vehicle, thrust, power).thrust_n
    thrust_opt = replace(thrust, u2_n=best_u2)
    details: dict = {"optimal_U2_n": best_u2, "paper_U2_n": thrust.u2_n, "pieces": PIECES,
                     "boost_n": boost_cfg.boost_n, "boost_fraction": boost_cfg.boost_fraction,
                     "plan_cpu_us": {f"{d:g} m": {"eet": _plan_us(d, vehicle, thrust, eet_cfg),
                                                  "eet_boost": _plan_us(d, vehicle, thrust_opt, boost_cfg)}
                                     for d in PLAN_TIMING_DEPTHS_M},
                     "depths": {}}

    def boosted_for_dive(depth: float) -> Callable[[ThrustConfig], Trajectory]:
        """The eet-boost plan of this dive with the boost that is best for it at the given U2 (design.optimal_boost)."""
        def trajectory(t: ThrustConfig) -> Trajectory:
            b = optimal_boost(0.0, depth, vehicle, t, boost_cfg, power)
            cfg = replace(boost_cfg, boost_n=b.thrust_n, boost_fraction=b.fraction) if b.fraction > 0 else eet_cfg
            return plan(0.0, 0.0, depth, vehicle, t, cfg)
        return trajectory

    hard: dict[str, tuple[Trajectory, float, Bound]] = {}
    for depth in DEPTHS_M:
        paper = plan(0.0, 0.0, depth, vehicle, thrust, eet_cfg)
        tuned = plan(0.0, 0.0, depth, vehicle, thrust_opt, eet_cfg)
        fast = plan(0.0, 0.0, depth, vehicle, thrust, fast_cfg)
        boost = plan(0.0, 0.0, depth, vehicle, thrust_opt, boost_cfg)
        bound_paper = min_energy(depth, paper.duration, paper, vehicle, thrust, power)
        bound_tuned = min_energy(depth, tuned.duration, tuned, vehicle, thrust, power)
        bound_boost = min_energy(depth, boost.duration, boost, vehicle, thrust, power)
        e_paper, e_tuned, e_fast, e_boost = (plan_energy_j(t, power) for t in (paper, tuned, fast, boost))
        if depth == HARD_DEPTH_M:
            hard = {"eet_optimal_u2": (tuned, e_tuned, bound_tuned), "eet_boost": (boost, e_boost, bound_boost)}
        dive_boost = optimal_boost(0.0, depth, vehicle, thrust_opt, boost_cfg, power)
        row = {
            "eet_paper": {"arrival_s": paper.duration, "energy_j": e_paper,
                          "ratio_to_bound": e_paper / bound_paper.energy_j},
            "time_optimal": {"arrival_s": fast.duration, "energy_j": e_fast,
                             "ratio_to_bound": e_fast / bound_paper.energy_j},
            "eet_optimal_u2": {"arrival_s": tuned.duration, "energy_j": e_tuned,
                               "ratio_to_bound": e_tuned / bound_tuned.energy_j},
            "eet_boost": {"arrival_s": boost.duration, "energy_j": e_boost,
                          "ratio_to_bound": e_boost / bound_boost.energy_j,
                          "segments": [s.to_dict() for s in boost.segments]},
            "eet_boost_best_for_dive": {"boost_n": dive_boost.thrust_n, "fraction": dive_boost.fraction,
                                        "energy_j": dive_boost.energy_j,
                                        "configured_boost_over_it": e_boost / dive_boost.energy_j},
            "bound_at_paper_eet_time": bound_paper.__dict__,
            "bound_at_optimal_u2_time": bound_tuned.__dict__,
            "bound_at_eet_boost_time": bound_boost.__dict__,
            "eet_boost_u2_tuned_for_depth": _depth_tuned(depth, vehicle, thrust, power, boosted_for_dive(depth)),
        }
        if row["eet_optimal_u2"]["ratio_to_bound"] > TARGET_RATIO:
            row["eet_u2_tuned_for_depth"] = _depth_tuned(
                depth, vehicle, thrust, power, lambda t, d=depth: plan(0.0, 0.0, d, vehicle, t, eet_cfg))
        four = min_energy(depth, tuned.duration, tuned, vehicle, thrust, power, pieces=4)
        row["best_four_thrust_plan"] = {"energy_j": four.energy_j, "ratio_to_bound": four.energy_j / bound_tuned.energy_j,
                                        "thrusts_n": four.thrusts_n, "durations_s": four.durations_s}
        details["depths"][f"{depth:g} m"] = row
        print(f"    {depth:g} m: EET U2={thrust.u2_n:g} N {row['eet_paper']['ratio_to_bound']:.3f}, "
              f"time-optimal {row['time_optimal']['ratio_to_bound']:.3f}, "
              f"EET U2={best_u2:.1f} N {row['eet_optimal_u2']['ratio_to_bound']:.3f}, "
              f"EET-boost {row['eet_boost']['ratio_to_bound']:.3f} (with U2 and boost tuned for the dive "
              f"{row['eet_boost_u2_tuned_for_depth']['ratio_to_bound']:.3f}) x bound", flush=True)
    rows = details["depths"]
    worst_opt = max(r["eet_optimal_u2"]["ratio_to_bound"] for r in rows.values())
    boost_name = f"EET-boost (U3 = {boost_cfg.boost_n:g} N, fraction {boost_cfg.boost_fraction:g}, optimal U2)"
    figures = [
        Figure("EET with optimal U2 / minimum energy (worst depth)", worst_opt, "x",
               "SLSQP multiple-shooting minimum energy for the same arrival time", f"<= {TARGET_RATIO:g}",
               worst_opt <= TARGET_RATIO),
        *(Figure(f"{boost_name} / minimum energy, {name}", r["eet_boost"]["ratio_to_bound"], "x",
                 "minimum energy for the EET-boost's arrival time", f"<= {TARGET_RATIO:g}",
                 r["eet_boost"]["ratio_to_bound"] <= TARGET_RATIO) for name, r in rows.items()),
        Figure(f"paper's EET (U2 = {thrust.u2_n:g} N) / minimum energy (worst depth)",
               max(r["eet_paper"]["ratio_to_bound"] for r in rows.values()), "x",
               "minimum energy for the paper's EET arrival time", "report", None),
        Figure("best plan of 4 constant thrusts / minimum energy (worst depth)",
               max(r["best_four_thrust_plan"]["ratio_to_bound"] for r in rows.values()), "x",
               "minimum energy for the optimal-U2 EET's arrival time (12 pieces)", "report", None),
        Figure("time-optimal / minimum energy (worst depth)",
               max(r["time_optimal"]["ratio_to_bound"] for r in rows.values()),
               "x", "minimum energy for the paper's EET arrival time (time-optimal arrives earlier)", "report", None),
    ]
    notes = []
    for name, r in rows.items():
        ratio = r["eet_optimal_u2"]["ratio_to_bound"]
        if ratio > TARGET_RATIO:
            four, dive_tuned = r["best_four_thrust_plan"], r["eet_u2_tuned_for_depth"]
            notes.append(f"{name}: the optimal-U2 EET is {ratio:.3f}x the minimum, the paper's structure: a short dive "
                         f"is mostly its slow acceleration at U2 towards xi v_m while the hotel load runs; tuning U2 "
                         f"for this dive alone ({dive_tuned['U2_n']:.1f} N) gives {dive_tuned['ratio_to_bound']:.3f}; "
                         f"the minimum boosts harder first (4 constant thrusts "
                         f"{', '.join(f'{u:.1f}' for u in four['thrusts_n'])} N reach {four['ratio_to_bound']:.3f}x), "
                         f"and so does the eet-boost planner: {r['eet_boost']['ratio_to_bound']:.3f}x")
        if r["eet_boost"]["ratio_to_bound"] > TARGET_RATIO:
            notes.append(f"{name}: the EET-boost is {r['eet_boost']['ratio_to_bound']:.3f}x the minimum")
    planners = {"eet_paper": f"paper's EET, U2 = {thrust.u2_n:g} N",
                "eet_optimal_u2": f"EET, optimal U2 = {best_u2:.1f} N",
                "eet_boost": f"eet-boost, U3 = {boost_cfg.boost_n:g} N then optimal U2",
                "time_optimal": "time-optimal (against the paper EET's bound)"}
    figure = plot_energy(DEPTHS_M, {label: [r[key]["ratio_to_bound"] for r in rows.values()]
                                    for key, label in planners.items()},
                         {planners[key]: dive for key, dive in hard.items()})
    plot = save_plot(figure, "energy_optimum")
    return Result("energy_optimum", figures, details, notes, time.perf_counter() - began, plot=plot)
