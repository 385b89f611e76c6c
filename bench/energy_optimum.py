"""Energy against the true optimum: a numerical minimum-energy control of the same dive is the bound.

The bound: minimise the electrical energy (thrusters plus hotel load, the configured PowerModel) of a
descent from rest at 0 to rest at the target, with A z'' + C z'|z'| + N = U, U within the thrust
bounds, arriving no later than a time budget T. Direct multiple shooting: M pieces of constant
thrust U_k and free duration h_k (sum h_k <= T), the state at each piece's start a variable, each
piece integrated with the plant's own RK4 (uvsitl.plant.rk4_step); SLSQP from scipy, warm-started
from the EET. The piecewise-linear, convex T200 power curve enters exactly through an epigraph
variable P_k >= every line of the curve at |U_k| (smooth constraints for SLSQP).

Compared, for each depth: the paper's EET (U2 = 46 N) and the time-optimal plan against the bound
for the paper's EET arrival time; the EET with the energy-optimal U2 (firmware_sim.design) and the
eet-boost planner (the configured boost, then the EET at that U2) each against the bound for its own
(later) arrival time. Each plan's energy is its designed thrust over its segments plus the hotel load
until arrival (firmware_sim.energy.plan_energy_j). Also, to show what is left: the same optimisation
restricted to 4 constant-thrust pieces; the boost that is best for each dive (design.optimal_boost)
against the configured one; the eet-boost with U2 (and its boost) tuned for the dive (depth-aware U2),
and, where the optimal-U2 EET misses, that EET with U2 tuned for the dive; CPU time per eet-boost plan.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from bench.common import Figure, Result, seconds_per_call
from firmware_sim.energy import PowerModel, plan_energy_j, power_lines
from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.planner import plan
from firmware_sim.trajectory import Trajectory
from uvsitl.config import load_config
from uvsitl.plant import PlantParams, rk4_step

DEPTHS_M = (2.0, 5.0, 12.0, 30.0)
PLAN_TIMING_DEPTHS_M = (2.0, 12.0)  # Plan II and Plan I, as bench/planner_speed
PIECES = 12
SUBSTEPS = 40
TARGET_RATIO = 1.05
MAX_ITER = 150  # SLSQP iterations; the energy settles long before (checked against 400 and 24 pieces)


@dataclass(frozen=True)
class Bound:
    """The numerical minimum energy (J) for arriving within budget_s, and how it was reached."""

    energy_j: float
    budget_s: float
    arrival_s: float
    thrusts_n: tuple[float, ...]
    durations_s: tuple[float, ...]
    max_defect: float
    iterations: int
    success: bool


def convex_lines(power: PowerModel) -> tuple[np.ndarray, np.ndarray]:
    """Slopes (W/N) and intercepts (W) of the lines whose maximum at |U| is the thrusters' power.

    Exact for a convex piecewise-linear table (the T200 curves are convex: slopes rise with thrust).
    """
    lines = power_lines(power)
    if lines is None:
        raise ValueError(f"the bound needs a tabulated power curve, not {power.curve!r}")
    _, slopes, intercepts = lines
    if np.any(np.diff(slopes) < 0):
        raise ValueError(f"power curve {power.curve!r} is not convex; the epigraph would under-estimate it")
    return slopes, intercepts


def _propagate(z: np.ndarray, v: np.ndarray, u: np.ndarray, h: np.ndarray, plant: PlantParams) -> tuple:
    step = h / SUBSTEPS
    for _ in range(SUBSTEPS):
        z, v = rk4_step(0.0, z, v, u, step, plant)
    return z, v


def min_energy(target_m: float, budget_s: float, warm: Trajectory, vehicle: VehicleModel, thrust: ThrustConfig,
               power: PowerModel, pieces: int = PIECES) -> Bound:
    """The minimum-energy descent to rest at target_m within budget_s, warm-started from the plan warm."""
    m = pieces
    plant = PlantParams.nominal(vehicle)
    slopes, intercepts = convex_lines(power)
    # scales: every variable and constraint of order one
    zs, vs, us, hs, ps = target_m, 1.0, max(abs(thrust.min_n), abs(thrust.max_n)), budget_s / m, 100.0
    e_ref = plan_energy_j(warm, power)

    def unpack(x: np.ndarray) -> tuple[np.ndarray, ...]:
        z = np.concatenate(([0.0], x[: m - 1] * zs))
        v = np.concatenate(([0.0], x[m - 1: 2 * m - 2] * vs))
        u, h, p = x[2 * m - 2: 3 * m - 2] * us, x[3 * m - 2: 4 * m - 2] * hs, x[4 * m - 2:] * ps
        return z, v, u, h, p

    def objective(x: np.ndarray) -> tuple[float, np.ndarray]:
        _, _, _, h, p = unpack(x)
        grad = np.zeros_like(x)
        grad[3 * m - 2: 4 * m - 2] = (p + power.hotel_w) * hs / e_ref
        grad[4 * m - 2:] = h * ps / e_ref
        return float(np.sum((p + power.hotel_w) * h)) / e_ref, grad

    def defects(x: np.ndarray) -> np.ndarray:
        z, v, u, h, _ = unpack(x)
        z_end, v_end = _propagate(z, v, u, h, plant)
        z_next = np.concatenate((z[1:], [target_m]))
        v_next = np.concatenate((v[1:], [0.0]))
        return np.concatenate(((z_end - z_next) / zs, (v_end - v_next) / vs))

    def defects_jac(x: np.ndarray) -> np.ndarray:
        """Each piece depends on its own (z, v, U, h) only: four perturbations give the whole Jacobian."""
        z, v, u, h, _ = unpack(x)
        jac = np.zeros((2 * m, x.size))
        # the four central-difference pairs of every piece, propagated in one batch of 8 m pieces
        base = np.stack([z, v, u, h])
        eps = 1e-6 * np.maximum(1.0, np.abs(base))
        trials = np.repeat(base[:, None, :], 8, axis=1)
        for which in range(4):
            trials[which, 2 * which] += eps[which]
            trials[which, 2 * which + 1] -= eps[which]
        z_end, v_end = (a.reshape(8, m) for a in _propagate(*trials.reshape(4, 8 * m), plant))
        k_all = np.arange(m)
        # columns of z_k, v_k (k >= 1; piece 0 starts at the fixed rest state), U_k, h_k
        for which, scale, first_col in ((0, zs, -1), (1, vs, m - 2), (2, us, 2 * m - 2), (3, hs, 3 * m - 2)):
            k = k_all[1:] if which < 2 else k_all
            width = 2 * eps[which] / scale
            jac[k, k + first_col] = ((z_end[2 * which] - z_end[2 * which + 1]) / width / zs)[k]
            jac[m + k, k + first_col] = ((v_end[2 * which] - v_end[2 * which + 1]) / width / vs)[k]
        k = np.arange(m - 1)
        jac[k, k] -= 1.0  # - z_{k+1}
        jac[m + k, m - 1 + k] -= 1.0  # - v_{k+1}
        return jac

    n_lines = slopes.size
    ineq_a = np.zeros((2 * n_lines * m + 1, 5 * m - 2))
    ineq_b = np.zeros(2 * n_lines * m + 1)
    r = 0
    for k in range(m):
        for sign in (1.0, -1.0):
            for s, c in zip(slopes, intercepts, strict=True):
                ineq_a[r, 4 * m - 2 + k] = ps  # P_k - sign s U_k - c >= 0
                ineq_a[r, 2 * m - 2 + k] = -sign * s * us
                ineq_b[r] = -c
                r += 1
    ineq_a[r, 3 * m - 2: 4 * m - 2] = -hs  # budget - sum h >= 0
    ineq_b[r] = budget_s

    x0 = _warm_start(warm, m, power, (zs, vs, us, hs, ps))
    bounds = ([(None, None)] * (2 * m - 2) + [(thrust.min_n / us, thrust.max_n / us)] * m
              + [(0.0, budget_s / hs)] * m + [(0.0, None)] * m)
    res = minimize(objective, x0, jac=True, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "eq", "fun": defects, "jac": defects_jac},
                                {"type": "ineq", "fun": lambda x: ineq_a @ x + ineq_b, "jac": lambda x: ineq_a}],
                   options={"maxiter": MAX_ITER, "ftol": 1e-10})
    _, _, u, h, _ = unpack(res.x)
    # the energy of the found control, with the true power curve rather than the epigraph variable
    energy = float(np.sum((power.power_w(u)) * h))
    return Bound(energy, budget_s, float(np.sum(h)), tuple(u.tolist()), tuple(h.tolist()),
                 float(np.max(np.abs(defects(res.x)))), int(res.nit), bool(res.success))


def _warm_start(traj: Trajectory, m: int, power: PowerModel, scales: tuple[float, ...]) -> np.ndarray:
    """The plan's segments cut into m pieces (in proportion to their durations), states sampled on it."""
    zs, vs, us, hs, ps = scales
    moving = [s for s in traj.segments if s.kind != "hold"]
    counts = _share(m, [s.duration for s in moving])
    u, h, starts = [], [], []
    for seg, count in zip(moving, counts, strict=True):
        for i in range(count):
            u.append(seg.thrust_n)
            h.append(seg.duration / count)
            starts.append(seg.t_start + i * seg.duration / count)
    z, v, _ = traj.sample(np.asarray(starts[1:]))
    u_arr = np.asarray(u)
    p = np.asarray(power.thruster_power_w(u_arr))
    return np.concatenate((z / zs, v / vs, u_arr / us, np.asarray(h) / hs, p / ps))


def _share(m: int, durations: list[float]) -> list[int]:
    """m pieces split across segments in proportion to their durations, at least one each."""
    counts = [1] * len(durations)
    total = sum(durations)
    for _ in range(m - len(durations)):
        i = max(range(len(durations)), key=lambda j: durations[j] / total - counts[j] / m)
        counts[i] += 1
    return counts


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


def _plan_us(depth: float, vehicle: VehicleModel, thrust: ThrustConfig, cfg: PlannerConfig) -> float:
    """CPU microseconds per plan of the dive 0 -> depth (best of repeats)."""
    return 1e6 * seconds_per_call(lambda: plan(0.0, 0.0, depth, vehicle, thrust, cfg), min_time_s=0.1, repeat=3)


def run() -> Result:
    from firmware_sim.design import optimal_boost, optimal_cruise_thrust  # the design tool: fail loudly if missing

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

    for depth in DEPTHS_M:
        paper = plan(0.0, 0.0, depth, vehicle, thrust, eet_cfg)
        tuned = plan(0.0, 0.0, depth, vehicle, thrust_opt, eet_cfg)
        fast = plan(0.0, 0.0, depth, vehicle, thrust, fast_cfg)
        boost = plan(0.0, 0.0, depth, vehicle, thrust_opt, boost_cfg)
        bound_paper = min_energy(depth, paper.duration, paper, vehicle, thrust, power)
        bound_tuned = min_energy(depth, tuned.duration, tuned, vehicle, thrust, power)
        bound_boost = min_energy(depth, boost.duration, boost, vehicle, thrust, power)
        e_paper, e_tuned, e_fast, e_boost = (plan_energy_j(t, power) for t in (paper, tuned, fast, boost))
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
    return Result("energy_optimum", figures, details, notes, time.perf_counter() - began)
