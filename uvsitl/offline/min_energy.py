"""The numerical minimum-energy descent: the lower bound the closed-form planners are measured against.

Minimise the electrical energy (thrusters plus hotel load, the configured PowerModel) of a descent from
rest at 0 to rest at the target, with A z'' + C z'|z'| + N = U, U within the thrust bounds, arriving no
later than a time budget T. Direct multiple shooting: M pieces of constant thrust U_k and free duration
h_k (sum h_k <= T), the state at each piece's start a variable, each piece integrated with the plant's own
RK4 (uvsitl.world.plant.rk4_step); SLSQP from scipy, warm-started from a plan. The piecewise-linear, convex T200
power curve enters exactly through an epigraph variable P_k >= every line of the curve at |U_k| (smooth
constraints for SLSQP). The bound is the energy of the control found, so it is feasible: the true optimum
can only be lower (24 pieces and 400 iterations moved it by under 0.3 % at 12 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from firmware_sim.control.energy import PowerModel, plan_energy_j, power_lines
from firmware_sim.jit import kernel
from firmware_sim.model import ThrustConfig, VehicleModel
from firmware_sim.control.trajectory import Trajectory
from uvsitl.world.plant import PlantParams, rk4_step

PIECES = 12
SUBSTEPS = 40
# SLSQP iterations: the bench's bounds converge in 30-410 (at 150 the 30 m one for the paper EET was 0.3 % high);
# the 5 m one at the paper EET's time stalls with defects ~1e-6 m, its energy steady to 0.003 % from 150 on
MAX_ITER = 500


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


def convex_lines(power: PowerModel) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Slopes (W/N) and intercepts (W) of the lines whose maximum at |U| is the thrusters' power, forward
    (U >= 0) then reverse (U < 0).

    Exact for convex piecewise-linear tables through 0 W at rest (the T200 curves are: slopes rise with
    thrust); a line of one direction is then <= 0 W in the other, so the maximum over both sets is the power.
    """
    out = []
    for reverse in (False, True):
        lines = power_lines(power, reverse)
        if lines is None:
            raise ValueError(f"the bound needs a tabulated power curve, not {power.curve!r}")
        _, slopes, intercepts = lines
        if np.any(np.diff(slopes) < 0):
            raise ValueError(f"power curve {power.curve!r} is not convex; the epigraph would under-estimate it")
        out.append((slopes, intercepts))
    return out[0], out[1]


@kernel
def _propagate_into(z: np.ndarray, v: np.ndarray, u: np.ndarray, h: np.ndarray, substeps: int, plant: np.ndarray,
                    z_end: np.ndarray, v_end: np.ndarray) -> None:
    """Each piece i from (z[i] m, v[i] m/s) under thrust u[i] (N) for h[i] s, in substeps RK4 steps, into z_end/v_end."""
    for i in range(z.size):
        zi, vi, step = z[i], v[i], h[i] / substeps
        for _ in range(substeps):
            zi, vi = rk4_step(0.0, zi, vi, u[i], step, plant)
        z_end[i], v_end[i] = zi, vi


def _propagate(z: np.ndarray, v: np.ndarray, u: np.ndarray, h: np.ndarray, plant: PlantParams) -> tuple:
    """The pieces' end states (m, m/s) for arrays of start states, thrusts and durations."""
    z, v, u, h = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (z, v, u, h)))
    z_end, v_end = np.empty(z.shape), np.empty(z.shape)
    _propagate_into(*(np.ascontiguousarray(x).ravel() for x in (z, v, u, h)), SUBSTEPS, plant.row, z_end.ravel(),
                    v_end.ravel())
    return z_end, v_end


def min_energy(target_m: float, budget_s: float, warm: Trajectory, vehicle: VehicleModel, thrust: ThrustConfig,
               power: PowerModel, pieces: int = PIECES) -> Bound:
    """The minimum-energy descent to rest at target_m within budget_s, warm-started from the plan warm."""
    m = pieces
    plant = PlantParams.nominal(vehicle)
    forward, reverse = convex_lines(power)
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

    n_lines = forward[0].size + reverse[0].size
    ineq_a = np.zeros((n_lines * m + 1, 5 * m - 2))
    ineq_b = np.zeros(n_lines * m + 1)
    r = 0
    for k in range(m):
        for sign, (slopes, intercepts) in ((1.0, forward), (-1.0, reverse)):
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
