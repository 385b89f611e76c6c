"""Energy against the true optimum: a numerical minimum-energy control of the same dive is the bound.

The bound: minimise the electrical energy (thrusters plus hotel load, the configured PowerModel) of a
descent from rest at 0 to rest at the target, with A z'' + C z'|z'| + N = U, U within the thrust
bounds, arriving no later than a time budget T. Direct multiple shooting: M pieces of constant
thrust U_k and free duration h_k (sum h_k <= T), the state at each piece's start a variable, each
piece integrated with the plant's own RK4 (uvsitl.plant.rk4_step); SLSQP from scipy, warm-started
from the EET. The piecewise-linear, convex T200 power curve enters exactly through an epigraph
variable P_k >= every line of the curve at |U_k| (smooth constraints for SLSQP).

Compared, for each depth: the paper's EET (U2 = 46 N) and the time-optimal plan against the bound
for the paper's EET arrival time; the EET with the energy-optimal U2 (firmware_sim.design) against
the bound for its own (later) arrival time. Each plan's energy is its designed thrust over its
segments plus the hotel load until arrival (firmware_sim.energy.plan_energy_j). Where the EET misses,
the same optimisation restricted to 4 constant-thrust pieces shows what a richer closed-form planner
(boost, cruise, taper, coast) would reach, and an EET with U2 tuned for that one dive what tuning alone does.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from bench.common import Figure, Result
from firmware_sim.energy import GRAVITY, T200_CURVES, PowerModel, plan_energy_j
from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.planner import plan
from firmware_sim.trajectory import Trajectory
from uvsitl.config import load_config
from uvsitl.plant import PlantParams, rk4_step

DEPTHS_M = (2.0, 5.0, 12.0, 30.0)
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


def power_lines(power: PowerModel) -> tuple[np.ndarray, np.ndarray]:
    """Slopes (W/N) and intercepts (W) of the lines whose maximum at |U| is the thrusters' power.

    Exact for a convex piecewise-linear table (the T200 curves are convex: slopes rise with thrust).
    """
    if power.curve not in T200_CURVES:
        raise ValueError(f"the bound needs a tabulated power curve, not {power.curve!r}")
    kgf, watts = (np.asarray(x) for x in T200_CURVES[power.curve])
    slopes = np.diff(watts) / np.diff(kgf)
    if np.any(np.diff(slopes) < 0):
        raise ValueError(f"power curve {power.curve!r} is not convex; the epigraph would under-estimate it")
    intercepts = watts[:-1] - slopes * kgf[:-1]
    return slopes / GRAVITY, power.thrusters * intercepts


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
    slopes, intercepts = power_lines(power)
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
                 cfg: PlannerConfig) -> dict:
    """The EET whose U2 minimises this dive's energy (not the cruise's energy per metre), against its bound."""
    def energy(u2: float) -> float:
        return plan_energy_j(plan(0.0, 0.0, depth, vehicle, replace(thrust, u2_n=u2), cfg), power)

    best = minimize_scalar(energy, bounds=(vehicle.N + 1e-3 * (thrust.max_n - vehicle.N), thrust.max_n),
                           method="bounded", options={"xatol": 1e-3})
    traj = plan(0.0, 0.0, depth, vehicle, replace(thrust, u2_n=float(best.x)), cfg)
    bound = min_energy(depth, traj.duration, traj, vehicle, thrust, power)
    return {"U2_n": float(best.x), "arrival_s": traj.duration, "energy_j": float(best.fun),
            "ratio_to_bound": float(best.fun) / bound.energy_j, "bound": bound.__dict__}


def run() -> Result:
    from firmware_sim.design import optimal_cruise_thrust  # the lead's design tool: fail loudly if missing

    began = time.perf_counter()
    config = load_config()
    vehicle, thrust, power, planner = config.vehicle(), config.thrust(), config.power(), config.planner()
    eet_cfg = PlannerConfig("eet", planner.xi, planner.continuous, planner.max_depth_m)
    fast_cfg = replace(eet_cfg, kind="time-optimal")
    best_u2 = optimal_cruise_thrust(vehicle, thrust, power).thrust_n
    thrust_opt = replace(thrust, u2_n=best_u2)
    details: dict = {"optimal_U2_n": best_u2, "paper_U2_n": thrust.u2_n, "pieces": PIECES, "depths": {}}
    worst_opt = 0.0
    for depth in DEPTHS_M:
        paper = plan(0.0, 0.0, depth, vehicle, thrust, eet_cfg)
        tuned = plan(0.0, 0.0, depth, vehicle, thrust_opt, eet_cfg)
        fast = plan(0.0, 0.0, depth, vehicle, thrust, fast_cfg)
        bound_paper = min_energy(depth, paper.duration, paper, vehicle, thrust, power)
        bound_tuned = min_energy(depth, tuned.duration, tuned, vehicle, thrust, power)
        e_paper, e_tuned, e_fast = (plan_energy_j(t, power) for t in (paper, tuned, fast))
        row = {
            "eet_paper": {"arrival_s": paper.duration, "energy_j": e_paper,
                          "ratio_to_bound": e_paper / bound_paper.energy_j},
            "time_optimal": {"arrival_s": fast.duration, "energy_j": e_fast,
                             "ratio_to_bound": e_fast / bound_paper.energy_j},
            "eet_optimal_u2": {"arrival_s": tuned.duration, "energy_j": e_tuned,
                               "ratio_to_bound": e_tuned / bound_tuned.energy_j},
            "bound_at_paper_eet_time": bound_paper.__dict__,
            "bound_at_optimal_u2_time": bound_tuned.__dict__,
        }
        four = min_energy(depth, tuned.duration, tuned, vehicle, thrust, power, pieces=4)
        row["best_four_thrust_plan"] = {"energy_j": four.energy_j, "ratio_to_bound": four.energy_j / bound_tuned.energy_j,
                                        "thrusts_n": four.thrusts_n, "durations_s": four.durations_s}
        if row["eet_optimal_u2"]["ratio_to_bound"] > TARGET_RATIO:
            row["eet_u2_tuned_for_depth"] = _depth_tuned(depth, vehicle, thrust, power, eet_cfg)
        details["depths"][f"{depth:g} m"] = row
        worst_opt = max(worst_opt, row["eet_optimal_u2"]["ratio_to_bound"])
        print(f"    {depth:g} m: EET U2={thrust.u2_n:g} N {row['eet_paper']['ratio_to_bound']:.3f}, "
              f"time-optimal {row['time_optimal']['ratio_to_bound']:.3f}, "
              f"EET U2={best_u2:.1f} N {row['eet_optimal_u2']['ratio_to_bound']:.3f} x bound", flush=True)
    rows = details["depths"].values()
    figures = [
        Figure("EET with optimal U2 / minimum energy (worst depth)", worst_opt, "x",
               "SLSQP multiple-shooting minimum energy for the same arrival time", f"<= {TARGET_RATIO:g}",
               worst_opt <= TARGET_RATIO),
        Figure(f"paper's EET (U2 = {thrust.u2_n:g} N) / minimum energy (worst depth)",
               max(r["eet_paper"]["ratio_to_bound"] for r in rows), "x",
               "minimum energy for the paper's EET arrival time", "report", None),
        Figure("best plan of 4 constant thrusts / minimum energy (worst depth)",
               max(r["best_four_thrust_plan"]["ratio_to_bound"] for r in rows), "x",
               "minimum energy for the optimal-U2 EET's arrival time (12 pieces)", "report", None),
        Figure("time-optimal / minimum energy (worst depth)", max(r["time_optimal"]["ratio_to_bound"] for r in rows),
               "x", "minimum energy for the paper's EET arrival time (time-optimal arrives earlier)", "report", None),
    ]
    notes = []
    for name, r in details["depths"].items():
        ratio = r["eet_optimal_u2"]["ratio_to_bound"]
        if ratio > TARGET_RATIO:
            four = r["best_four_thrust_plan"]
            tuned_text = (f"; tuning U2 for this dive alone ({r['eet_u2_tuned_for_depth']['U2_n']:.1f} N) gives "
                          f"{r['eet_u2_tuned_for_depth']['ratio_to_bound']:.3f}" if "eet_u2_tuned_for_depth" in r else "")
            notes.append(f"{name}: the optimal-U2 EET is {ratio:.3f}x the minimum: a short dive is mostly its slow "
                         f"acceleration at U2 towards xi v_m{tuned_text}; the minimum boosts harder first, and a plan of "
                         f"4 constant thrusts ({', '.join(f'{u:.1f}' for u in four['thrusts_n'])} N) reaches "
                         f"{four['ratio_to_bound']:.3f}x")
    return Result("energy_optimum", figures, details, notes, time.perf_counter() - began)
