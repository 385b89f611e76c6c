"""Monte-Carlo of closed-loop dives: N random plants, each flown by the compiled dive kernel, on every core.

Every run flies the same plan with the same controller (designed for the nominal vehicle, Eqs. 38-47);
only the plant differs. A run's draw (Eqs. 48-51 with random amplitudes and phases) is a plant row
(uvsitl.world.plant.PLANT) that depends on the seed and the run's index alone, so any single run can
be replayed with uvsitl.offline.simulate.simulate and gives the same numbers, and the runs may be flown in
chunks of any size. A chunk is one call of fly_batch: numba's threads share its runs (prange).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from firmware_sim.control.energy import PowerModel, PowerTable
from firmware_sim.errors import UvsitlError
from firmware_sim.estimation.ardusub_depth import ArduSubDepth
from firmware_sim.jit import kernel, prange, set_threads
from firmware_sim.model import ControllerConfig, ThrustConfig, VehicleModel
from firmware_sim.control.smc import smc_design
from firmware_sim.control.trajectory import REFERENCE_SIZE, SEGMENT, Trajectory, sample_grid
from uvsitl.world.plant import PLANT, PlantParams
from firmware_sim.control.ardusub_psc import PscParams, SpeedLimits
from uvsitl.offline.simulate import LANES, LOG_SIZE, OUTCOME, Outcome, SimResult, fly_group, simulate_psc

PERCENTILES = (("p5", 5.0), ("p50", 50.0), ("p95", 95.0))
METRICS = ("arrival_time_s", "peak_depth_error_m", "peak_thrust_n", "energy_j", "overshoot_m", "hold_error_m")
SUMMARY_METRICS = (*METRICS, "hold_rms_m")  # every per-run figure summarise gives percentiles of
CHUNK_RUNS = 1024  # runs per compiled call: the progress is reported between chunks
GROUP_RUNS = LANES  # runs one thread steps together, in the vector unit (uvsitl.offline.simulate.fly_lanes)
DRAW_BLOCK = 1024  # runs drawn from one generator seeded with (seed, block): a run's draw is the same in any batch


def draw_plants(seed: int, runs: int, vehicle: VehicleModel, a_bound: float, d_bound_n: float,
                omega: float = 2.0, thrust_limits_n: tuple[float, float] = (-math.inf, math.inf),
                first: int = 0) -> np.ndarray:
    """The random plants of runs first .. first + runs - 1 as rows of a (runs, PLANT.size) array (Eqs. 48-51).

    A's amplitude is drawn in [0, a_bound] and C's separately in [-a_bound, a_bound] (so C may vary
    with or against A), the phase of their common sine and of the disturbance in [0, 2 pi) rad, the
    disturbance amplitude in [0, d_bound_n] N; A, C, N are the vehicle's estimates, thrust_limits_n (N) what
    their thrusters give (firmware_sim.control.thrusters.thrust_limits_n). Run i's values come from the generator of
    block i // DRAW_BLOCK, seeded with (seed, block): they depend on neither runs nor first, so a campaign
    cut into chunks anywhere (uvsitl.offline.campaign) flies the same plants.
    """
    rows = np.tile(PlantParams.nominal(vehicle, omega=omega, thrust_min_n=thrust_limits_n[0],
                                       thrust_max_n=thrust_limits_n[1]).row, (runs, 1))
    for block in range(first // DRAW_BLOCK, -(-(first + runs) // DRAW_BLOCK)):
        rng = np.random.default_rng((seed, block))
        lo, hi = max(first, block * DRAW_BLOCK), min(first + runs, (block + 1) * DRAW_BLOCK)
        part = rows[lo - first:hi - first]
        for column, low, high in ((PLANT.a, 0.0, a_bound), (PLANT.a_c, -a_bound, a_bound),
                                  (PLANT.wobble_phase, 0.0, 2.0 * math.pi), (PLANT.disturbance_n, 0.0, d_bound_n),
                                  (PLANT.phase, 0.0, 2.0 * math.pi)):
            part[:, column] = rng.uniform(low, high, DRAW_BLOCK)[lo - block * DRAW_BLOCK:hi - block * DRAW_BLOCK]
    rows[:, PLANT.omega] = omega
    return rows


def plant_of_run(plants: np.ndarray, i: int) -> PlantParams:
    """The plant of run i of a batch, to replay it with uvsitl.offline.simulate.simulate."""
    return PlantParams.from_row(plants[i])


@dataclass(frozen=True)
class Outcomes:
    """Per-run results, arrays of shape (runs,), SI units, defined as in uvsitl.offline.simulate.SimResult.summary.

    Every figure is taken at the steps t_k = t_start + k dt of the run (z_k the depth at t_k, before step k):
    arrival_time_s: first time after which |z - target| stays within the tolerance (nan: never);
    peak_depth_error_m: max |z - z_d|; peak_thrust_n: max |U|; energy_j: electrical energy of the run;
    saturated: True where the commanded thrust ever reached a bound (so "within the thrust bounds" is ~saturated);
    overshoot_m: how far the vehicle went past the target in the direction of the dive,
    max(0, max_k s (z_k - target)) with s = +1 when the target is at or below the start, -1 when above;
    hold_error_m: max |z_k - z_d(t_k)| over t_k >= the planned arrival t_end, the error while holding the
    target depth (SimResult.summary's steady_depth_error_m; nan when the run ends before t_end);
    hold_rms_m: sqrt(mean_k (z_k - z_d(t_k))^2) over the same steps, the typical hold error (nan likewise).
    """

    arrival_time_s: np.ndarray
    peak_depth_error_m: np.ndarray
    peak_thrust_n: np.ndarray
    energy_j: np.ndarray
    saturated: np.ndarray
    overshoot_m: np.ndarray
    hold_error_m: np.ndarray
    hold_rms_m: np.ndarray

    @classmethod
    def from_array(cls, out: np.ndarray) -> Outcomes:
        """The outcomes of fly_batch's array, an OUTCOME row a run."""
        columns = {name: out[:, j].copy() for name, j in OUTCOME._asdict().items()}
        return cls(**columns | {"saturated": columns["saturated"] > 0.0})


@kernel(parallel=True)
def fly_batch(table: np.ndarray, t_start: float, t_end: float, steps: int, dt: float, design: np.ndarray,
              plants: np.ndarray, power: PowerTable, z_target: float, tolerance_m: float, out: np.ndarray) -> None:
    """out[i] = uvsitl.offline.simulate.fly_group's OUTCOME row for plant row plants[i], the trajectory's table sampled
    once for all; groups of GROUP_RUNS runs are shared by numba's threads."""
    ref = np.empty((steps, REFERENCE_SIZE))
    sample_grid(table, t_start, dt, ref)
    no_log = np.empty((0, LOG_SIZE))
    groups = -(-plants.shape[0] // GROUP_RUNS)
    for g in prange(groups):
        lo, hi = g * GROUP_RUNS, min((g + 1) * GROUP_RUNS, plants.shape[0])
        fly_group(ref, t_start, dt, table[0, SEGMENT.z_start], table[0, SEGMENT.v_start], design, plants[lo:hi], power,
                  z_target, tolerance_m, t_end, out[lo:hi], no_log)


def fly(traj: Trajectory, vehicle: VehicleModel, ctrl: ControllerConfig, thrust: ThrustConfig,
        power: PowerModel, plants: np.ndarray, dt: float, duration: float, tolerance_m: float,
        progress: Callable[[float], None] | None = None, workers: int | None = None) -> Outcomes:
    """Fly traj with every plant row for duration s at step dt s, as simulate() does run by run."""
    return Outcomes.from_array(fly_rows(traj, vehicle, ctrl, thrust, power, plants, dt, duration, tolerance_m,
                                        progress, workers))


def fly_rows(traj: Trajectory, vehicle: VehicleModel, ctrl: ControllerConfig, thrust: ThrustConfig,
             power: PowerModel, plants: np.ndarray, dt: float, duration: float, tolerance_m: float,
             progress: Callable[[float], None] | None = None, workers: int | None = None) -> np.ndarray:
    """fly's outcomes as fly_batch leaves them, an OUTCOME row a run (what a chunk stores).

    The runs go in chunks of CHUNK_RUNS, each one compiled call on `workers` threads (default: every
    core); progress gets the fraction done (0..1) after each chunk.
    """
    runs = plants.shape[0]
    if runs == 0:
        raise UvsitlError("a Monte-Carlo batch needs at least one run")
    steps = int(round(duration / dt)) + 1
    design = smc_design(vehicle, ctrl, thrust)
    out = np.empty((runs, OUTCOME.size))
    set_threads(workers)
    for start in range(0, runs, CHUNK_RUNS):
        stop = min(start + CHUNK_RUNS, runs)
        fly_batch(traj.table, traj.t_start, traj.t_end, steps, dt, design,
                  np.ascontiguousarray(plants[start:stop]), power.table, traj.z_target, tolerance_m, out[start:stop])
        if progress is not None:
            progress(stop / runs)
    return out


def psc_outcomes(result: SimResult, thrust: ThrustConfig, tolerance_m: float) -> Outcome:
    """fly_group's OUTCOME row of a dive flown by ArduSub's controller: its own shaped path stands for z_d in the
    peak tracking error, and the hold figures are |z - target| from the plan's arrival on (where the SMC's z_d is
    the target)."""
    r, target = result, result.trajectory.z_target
    direction = 1.0 if target >= r.z[0] else -1.0
    held = np.abs(r.z[r.t >= r.trajectory.t_end] - target)
    saturated = np.any((r.thrust <= thrust.min_n) | (r.thrust >= thrust.max_n))
    return Outcome(arrival_time_s=r.arrival_time(tolerance_m), peak_depth_error_m=float(np.max(np.abs(r.z - r.z_d))),
                   peak_thrust_n=float(np.max(np.abs(r.thrust))), energy_j=float(r.energy_j[-1]),
                   saturated=float(saturated), overshoot_m=float(max(np.max(direction * (r.z - target)), 0.0)),
                   hold_error_m=float(np.max(held)) if held.size else math.nan,
                   hold_rms_m=float(np.sqrt(np.mean(held ** 2))) if held.size else math.nan)


def psc_rows(traj: Trajectory, params: PscParams, limits: SpeedLimits, thrust: ThrustConfig, power: PowerModel,
             plants: np.ndarray, dt: float, duration: float, tolerance_m: float,
             progress: Callable[[float], None] | None = None, sensing: ArduSubDepth | None = None) -> np.ndarray:
    """fly_rows' outcomes with ArduSub's depth controller flying traj's dive on each plant row (one compiled
    uvsitl.offline.simulate.fly_psc call a run), seeing the depth under sensing (None: the truth); progress gets
    the fraction done after each run."""
    if plants.shape[0] == 0:
        raise UvsitlError("a Monte-Carlo batch needs at least one run")
    out = np.empty((plants.shape[0], OUTCOME.size))
    for i in range(plants.shape[0]):
        result = simulate_psc(traj, params, limits, thrust, power, plant_of_run(plants, i), dt, duration,
                              sensing=sensing)
        out[i] = OUTCOME.pack(psc_outcomes(result, thrust, tolerance_m))
        if progress is not None:
            progress((i + 1) / plants.shape[0])
    return out


def percentiles(values: np.ndarray) -> dict[str, float | None]:
    """p5, p50, p95 and max of the finite values (None when there are none)."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return {name: None for name, _ in PERCENTILES} | {"max": None}
    out = {name: float(np.percentile(finite, q)) for name, q in PERCENTILES}
    return out | {"max": float(np.max(finite))}


def summarise(outcomes: Outcomes, planned_arrival_s: float | None = None) -> dict:
    """Percentiles of each SUMMARY_METRICS figure and, given the plan's t_end planned_arrival_s (s), of
    arrival_over_plan (arrival time / planned arrival: 1 is on time); the share of runs never saturated and the
    count that never arrived."""
    out: dict = {name: percentiles(getattr(outcomes, name)) for name in SUMMARY_METRICS}
    if planned_arrival_s is not None:
        out["arrival_over_plan"] = percentiles(outcomes.arrival_time_s / planned_arrival_s)
    out["within_thrust_bounds"] = float(np.mean(~outcomes.saturated))
    out["not_arrived"] = int(np.count_nonzero(~np.isfinite(outcomes.arrival_time_s)))
    return out
