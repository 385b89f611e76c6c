"""Offline closed loop: planner reference, SMC and plant at one fixed step, as in the paper's Fig. 3; or, with
controller.kind ardusub, ArduSub's depth controller (firmware_sim.control.ardusub_psc) on the same plant.

The controller sees the plant's true depth and velocity (no sensor model) and runs every step; the
plant integrates with RK4 under the thrust held over the step: the command itself (ideal thrusters) or what the
row's T200s give for it (uvsitl.world.propulsion, their state carried in the vehicle's state row). A whole dive is one call
of the compiled kernel fly_dive; the Monte-Carlo engine runs its fly_group on groups of its vehicles. ArduSub's
controller runs at its own 400 Hz loop, the plant stepped within each loop at no more than simulate.dt (fly_psc).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from firmware_sim.control import ardusub_psc as psc
from firmware_sim.control.ardusub_psc import ACCEL_DESIRED, POS_DESIRED, VEL_DESIRED, guided_step
from firmware_sim.control.energy import PowerModel, PowerTable, electrical_power_w
from firmware_sim.errors import PlanError
from firmware_sim.jit import VECTOR_WIDTH, kernel
from firmware_sim.model import ControllerConfig, ThrustConfig, VehicleModel
from firmware_sim.control.planner import plan
from firmware_sim.control.smc import MAX_N, MIN_N, smc_design, smc_integrate, smc_law
from firmware_sim.control.trajectory import V_START, Z_START, Trajectory, sample_grid
from uvsitl.config import Config
from uvsitl.world.build import plant_from_config
from uvsitl.world.plant import PROPULSION, WAVES, PlantParams, integrate, surface_acceleration, surface_step
from uvsitl.world.propulsion import (CELLS, CHARGE, MOTOR_DEAD_BAND, PLANT_STATE_FIELDS, START_CHARGE, THRUSTERS,
                                     VOLTAGE, open_circuit_v, propulsion_step)

CSV_COLUMNS = ("t", "z", "v", "a", "z_d", "v_d", "a_d", "U", "s", "energy_j")  # also the columns of fly_dive's log
OUTCOMES = ("arrival_time_s", "peak_depth_error_m", "peak_thrust_n", "energy_j", "saturated", "overshoot_m",
            "hold_error_m", "hold_rms_m")  # fly_group's result


@dataclass(frozen=True)
class SimResult:
    """Time series of one closed-loop run (SI units, one row per step) and its reference: the EET plan the SMC
    tracks (z_d, v_d, a_d its samples) or, controller ardusub, the plan the SMC would fly for the same dive, the
    arrival it is judged against, while z_d, v_d, a_d are ArduSub's own shaped path and s is nan."""

    trajectory: Trajectory
    t: np.ndarray
    z: np.ndarray
    v: np.ndarray
    a: np.ndarray
    z_d: np.ndarray
    v_d: np.ndarray
    a_d: np.ndarray
    thrust: np.ndarray
    s: np.ndarray
    energy_j: np.ndarray
    controller: str = "smc"

    def arrival_time(self, tolerance_m: float) -> float:
        """First time (s) after which the depth stays within tolerance of the target; nan if never."""
        outside = np.nonzero(np.abs(self.z - self.trajectory.z_target) > tolerance_m)[0]
        if outside.size == 0:
            return float(self.t[0])
        last = outside[-1]
        return float(self.t[last + 1]) if last + 1 < self.t.size else math.nan

    def summary(self, tolerance_m: float) -> dict:
        """The figures the paper reports for a run (SI units); steady error nan if the run ends before arrival."""
        settled = np.abs(self.z - self.z_d)[self.t >= self.trajectory.t_end]
        return {
            "planned_arrival_s": self.trajectory.t_end,
            "arrival_time_s": self.arrival_time(tolerance_m),
            "final_depth_m": float(self.z[-1]),
            "max_abs_error": {
                "depth_m": float(np.max(np.abs(self.z - self.z_d))),
                "velocity_mps": float(np.max(np.abs(self.v - self.v_d))),
                "accel_mps2": float(np.max(np.abs(self.a - self.a_d))),
            },
            "steady_depth_error_m": float(np.max(settled)) if settled.size else math.nan,
            "thrust_max_n": float(np.max(self.thrust)),
            "thrust_min_n": float(np.min(self.thrust)),
            "energy_j": float(self.energy_j[-1]),
            "controller": self.controller,
        }

    def dive_figures(self, tolerance_m: float, hold_from_s: float, min_n: float, max_n: float) -> dict:
        """What a comparison of controllers reports (SI units): the arrival (arrival_time; nan if never) and
        over the plan's, the overshoot past the target in the dive's direction, the electrical energy over the run
        and up to the arrival (nan if never), the RMS |z - target| from hold_from_s on (nan if the run ends
        before) and the time the thrust spent at a bound (within 1e-6 N of min_n or max_n)."""
        target, dt = self.trajectory.z_target, np.diff(self.t, append=2 * self.t[-1] - self.t[-2])
        arrival = self.arrival_time(tolerance_m)
        direction = 1.0 if target >= self.z[0] else -1.0
        held = self.z[self.t >= hold_from_s] - target
        bound = (self.thrust >= max_n - 1e-6) | (self.thrust <= min_n + 1e-6)
        return {"controller": self.controller, "arrival_time_s": arrival,
                "arrival_over_plan": arrival / self.trajectory.t_end,
                "overshoot_m": float(max(np.max(direction * (self.z - target)), 0.0)),
                "energy_j": float(self.energy_j[-1]),
                "energy_to_arrival_j": float(np.interp(arrival, self.t, self.energy_j)) if math.isfinite(arrival)
                else math.nan,
                "hold_rms_m": float(np.sqrt(np.mean(held ** 2))) if held.size else math.nan,
                "at_bounds_s": float(np.sum(dt[bound])),
                "thrust_min_n": float(np.min(self.thrust)), "thrust_max_n": float(np.max(self.thrust))}

    def write_csv(self, path: str | Path) -> None:
        """One row per step with the columns of CSV_COLUMNS."""
        cols = (self.t, self.z, self.v, self.a, self.z_d, self.v_d, self.a_d, self.thrust, self.s, self.energy_j)
        with open(path, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(CSV_COLUMNS)
            writer.writerows(zip(*(c.tolist() for c in cols), strict=True))


STATE_FIELDS = ("z", "v", "energy_j", "peak_error_m", "peak_thrust_n", "saturated", "last_outside", "overshoot_m",
                "hold_error_m", "smc_integral_ms", "hold_square_m2", "hold_steps", *PLANT_STATE_FIELDS)
(Z, V, ENERGY, PEAK_ERROR, PEAK_THRUST, SATURATED, LAST_OUTSIDE, OVERSHOOT, HOLD_ERROR, INTEGRAL, HOLD_SQUARE,
 HOLD_STEPS) = range(len(STATE_FIELDS) - len(PLANT_STATE_FIELDS))
THRUSTER_STATE = HOLD_STEPS + 1  # where the thrusters' and battery's state (PLANT_STATE_FIELDS) starts
LANES = 16  # vehicles fly_lanes steps together: four AVX2 vectors of four (fewer than 16, LLVM vectorises no loop
# that needs run-time alias checks)


@kernel
def at(field: int, i: int) -> int:
    """Where field (of STATE_FIELDS) of vehicle i is in fly_lanes' state array: field by field, LANES vehicles each.
    LANES is a constant, so the compiler sees that two fields never overlap and vectorises the loop over vehicles;
    unsigned, so numba adds no check for a negative index, which would hide the bounds from the compiler."""
    return np.uintp(field * LANES + i)


@kernel
def fly_step(k: int, t: float, holding: float, ref: np.ndarray, dt: float, direction: float, states: np.ndarray,
             i: int, design: np.ndarray, plant: np.ndarray, power: PowerTable, z_target: float, tolerance_m: float,
             thrusters: bool, log: np.ndarray) -> None:
    """Step k (at t = t_start + k dt, s) of vehicle i, whose state is at(field, i) of states, updated in place.

    The SMC thrust (Eqs. 38-47, design from firmware_sim.control.smc.smc_design, its integral surface's int(e) grown
    by this step's error as the firmware's ticks grow it) for the reference row ref[k]
    (z_d, v_d, a_d) is held over an RK4 step of the plant row (Eqs. 37, 48-51), through its T200s when
    thrusters is set (their state from THRUSTER_STATE on); the energy (the firmware's power model of the
    command), the peaks of |z - z_d| and |U|, whether U reached a bound and the last step with
    |z - z_target| > tolerance_m are kept, and before the step how far z is past z_target in the dive's direction
    (+1 down, -1 up) and, holding (1.0 from the planned arrival on, else 0.0), |z - z_d| and its square. log, if
    it has rows, gets row k (CSV_COLUMNS; energy through this step). Every choice per vehicle is a select, not a
    jump, so a loop over vehicles vectorises.
    """
    z, v = states[at(Z, i)], states[at(V, i)]
    z_d, v_d, a_d = ref[k, 0], ref[k, 1], ref[k, 2]
    states[at(OVERSHOOT, i)] = max(states[at(OVERSHOOT, i)], direction * (z - z_target))
    held = states[at(HOLD_ERROR, i)]
    states[at(HOLD_ERROR, i)] = max(held, abs(z - z_d)) if holding else held
    states[at(HOLD_SQUARE, i)] += holding * (z - z_d) * (z - z_d)
    states[at(HOLD_STEPS, i)] += holding
    integral = smc_integrate(states[at(INTEGRAL, i)], z - z_d, dt if k > 0 else 0.0, design)  # as the firmware's
    states[at(INTEGRAL, i)] = integral
    u, s, _ = smc_law(z, v, z_d, v_d, a_d, integral, design)
    states[at(ENERGY, i)] += electrical_power_w(u, power) * dt
    states[at(PEAK_ERROR, i)] = max(states[at(PEAK_ERROR, i)], abs(z - z_d))
    states[at(PEAK_THRUST, i)] = max(states[at(PEAK_THRUST, i)], abs(u))
    saturated, outside = states[at(SATURATED, i)], states[at(LAST_OUTSIDE, i)]
    states[at(SATURATED, i)] = 1.0 if u <= design[MIN_N] or u >= design[MAX_N] else saturated
    states[at(LAST_OUTSIDE, i)] = k if abs(z - z_target) > tolerance_m else outside
    given = u
    if thrusters:
        given = propulsion_step(u, dt, states[at(THRUSTER_STATE, i)::LANES], plant[PROPULSION:WAVES])
    if log.shape[0]:
        log[k, 0], log[k, 1], log[k, 2], log[k, 4], log[k, 5], log[k, 6] = t, z, v, z_d, v_d, a_d
        log[k, 3], log[k, 7], log[k, 8] = surface_acceleration(t, z, v, given, plant), u, s
        log[k, 9] = states[at(ENERGY, i)]
    states[at(Z, i)], states[at(V, i)] = surface_step(t, z, v, given, dt, plant)


@kernel(counted=False, vector_width=VECTOR_WIDTH)
def fly_lanes(ref: np.ndarray, t_start: float, dt: float, direction: float, design: np.ndarray, columns: np.ndarray,
              power: PowerTable, z_target: float, tolerance_m: float, t_hold_s: float, thrusters: bool, runs: int,
              states: np.ndarray, log: np.ndarray) -> None:
    """fly_group's steps for up to LANES vehicles: vehicle i's plant is columns[:, i], its state at(field, i) of
    states; through every row of ref, the hold figures kept from t_hold_s (s) on, direction +1 for a dive down and
    -1 up. With no waves, T200s, log or power law, all LANES lanes are stepped (those past runs copy a real one)
    in a loop the compiler vectorises; otherwise the first runs, one by one."""
    plain = columns.shape[0] == WAVES and not thrusters and log.shape[0] == 0 and power[3].shape[1] > 0
    for k in range(ref.shape[0]):
        t = t_start + dt * k
        holding = 1.0 if t >= t_hold_s else 0.0
        if plain:  # a loop of constant length with no T200s to step: LLVM vectorises this copy, not one loop for both
            for i in range(LANES):
                fly_step(k, t, holding, ref, dt, direction, states, i, design, columns[:, np.uintp(i)], power,
                         z_target, tolerance_m, False, log)
        else:
            for i in range(runs):
                fly_step(k, t, holding, ref, dt, direction, states, i, design, columns[:, np.uintp(i)], power,
                         z_target, tolerance_m, thrusters, log)


@kernel
def fly_group(ref: np.ndarray, t_start: float, dt: float, z0: float, v0: float, design: np.ndarray,
              plants: np.ndarray, power: PowerTable, z_target: float, tolerance_m: float, t_hold_s: float,
              out: np.ndarray, log: np.ndarray) -> None:
    """Fly each plant row of plants from (z0 m, v0 m/s) along ref, one row (z_d, v_d, a_d) per step of dt (s).

    LANES vehicles at a time advance step by step together, their states and plants a column each (structure
    of arrays), so the processor's vector unit runs four at once. The rows share their propulsion (as
    uvsitl.offline.montecarlo.draw_plants makes them): the first row's says whether they have T200s.
    out[i] gets plant i's OUTCOMES: the first time after which |z - z_target| stays within tolerance_m
    (nan: never), max |z - z_d| (m), max |U| (N), the electrical energy (J), 1.0 if U ever reached a bound,
    how far z went past z_target in the direction of the dive (m, >= 0), max |z - z_d| over the steps
    at t >= t_hold_s (m, the planned arrival: SimResult.summary's steady error; nan when no step is there) and
    over the same steps the RMS sqrt(mean (z - z_d)^2) (m, nan likewise).
    """
    steps, thrusters = ref.shape[0], plants[0, PROPULSION + THRUSTERS] > 0.0
    direction = 1.0 if z_target >= z0 else -1.0
    for lo in range(0, plants.shape[0], LANES):
        runs = min(LANES, plants.shape[0] - lo)
        columns = np.empty((plants.shape[1], LANES))
        states = np.zeros(len(STATE_FIELDS) * LANES)
        for i in range(LANES):
            row = plants[lo + min(i, runs - 1)]
            columns[:, i] = row
            states[at(Z, i)], states[at(V, i)], states[at(LAST_OUTSIDE, i)] = z0, v0, -1.0
            states[at(HOLD_ERROR, i)] = -1.0
            states[at(THRUSTER_STATE + CHARGE, i)] = row[PROPULSION + START_CHARGE]
            states[at(THRUSTER_STATE + VOLTAGE, i)] = open_circuit_v(row[PROPULSION + START_CHARGE],
                                                                    row[PROPULSION + CELLS])
        fly_lanes(ref, t_start, dt, direction, design, columns, power, z_target, tolerance_m, t_hold_s, thrusters,
                  runs, states, log)
        for i in range(runs):
            o = out[lo + i]
            after = states[at(LAST_OUTSIDE, i)] + 1.0
            o[0] = t_start + dt * after if after < steps else math.nan
            o[1], o[2], o[3] = states[at(PEAK_ERROR, i)], states[at(PEAK_THRUST, i)], states[at(ENERGY, i)]
            o[4], o[5] = states[at(SATURATED, i)], states[at(OVERSHOOT, i)]
            o[6] = states[at(HOLD_ERROR, i)] if states[at(HOLD_ERROR, i)] >= 0.0 else math.nan
            held = states[at(HOLD_STEPS, i)]
            o[7] = math.sqrt(states[at(HOLD_SQUARE, i)] / held) if held > 0.0 else math.nan


@kernel
def fly_dive(table: np.ndarray, t_start: float, steps: int, dt: float, design: np.ndarray, plant: np.ndarray,
             power: PowerTable, log: np.ndarray) -> None:
    """Fly a trajectory's table from its start state for steps steps of dt (s) with one plant row, into log."""
    fly_group(sample_grid(table, t_start, dt, steps), t_start, dt, table[0, Z_START], table[0, V_START], design,
              plant.reshape((1, plant.size)), power, 0.0, 0.0, math.inf, np.empty((1, len(OUTCOMES))), log)


def simulate(traj: Trajectory, vehicle: VehicleModel, ctrl: ControllerConfig, thrust: ThrustConfig,
             power: PowerModel, plant: PlantParams, dt: float, duration: float) -> SimResult:
    """Fly traj from its start state for duration s of simulated time at step dt s (one call of fly_dive)."""
    steps = int(round(duration / dt)) + 1
    log = np.empty((steps, len(CSV_COLUMNS)))
    fly_dive(traj.table, traj.t_start, steps, dt, smc_design(vehicle, ctrl, thrust), plant.row, power.table, log)
    return SimResult(traj, *(log[:, j].copy() for j in range(len(CSV_COLUMNS))))


@kernel
def fly_psc(t_start: float, z: float, v: float, a: float, loop_dt: float, steps: int, substeps: int, q: np.ndarray,
            x: np.ndarray, max_n: float, min_n: float, plant: np.ndarray, plant_state: np.ndarray, power: PowerTable,
            log: np.ndarray) -> None:
    """steps fast loops of loop_dt (s) of ArduSub's GUIDED from t_start (s, the plant's clock), depth z (m), rate
    v (m/s) and acceleration a (m/s^2) towards the goal in x, into log (CSV_COLUMNS): each loop the controller (parameter row q, state row x, engaged)
    sees the true depth, rate and acceleration and gives the force held over the loop's substeps RK4 steps of the
    plant row (its T200s' state plant_state); z_d, v_d, a_d are the controller's desired path (down positive), s
    nan, the energy the power model's through the loop."""
    energy = 0.0
    for k in range(steps):
        t = t_start + k * loop_dt
        u = guided_step(z, v, a, loop_dt, max_n, min_n, q, x)
        energy += electrical_power_w(u, power) * loop_dt
        log[k, 0], log[k, 1], log[k, 2], log[k, 3] = t, z, v, a
        log[k, 4], log[k, 5], log[k, 6] = -x[POS_DESIRED], -x[VEL_DESIRED], -x[ACCEL_DESIRED]
        log[k, 7], log[k, 8], log[k, 9] = u, math.nan, energy
        z, v, a = integrate(t, z, v, u, loop_dt / substeps, substeps, plant, plant_state)


def simulate_psc(traj: Trajectory, params: psc.PscParams, limits: psc.SpeedLimits, thrust: ThrustConfig,
                 power: PowerModel, plant: PlantParams, dt: float, duration: float, t_start_s: float = 0.0) -> SimResult:
    """ArduSub's depth controller flying traj's dive (its start, its target; traj stays the reference) for
    duration s at its 400 Hz loop, the plant stepped at no more than dt s (one call of fly_psc), from t_start_s on
    the plant's clock (its waves and gusts; the result's t is on that clock). The T200s of the plant, if any, get
    ArduSub's PWM for the thrust exactly: no motor dead-band step (ArduSub has none)."""
    loop_dt = 1.0 / psc.LOOP_HZ
    steps, substeps = int(round(duration / loop_dt)) + 1, max(1, math.ceil(loop_dt / dt - 1e-9))
    q = params.row()
    x = psc.new_state(q)
    z, v = traj.table[0, Z_START], traj.table[0, V_START]
    a = surface_acceleration(t_start_s, z, v, 0.0, plant.row)
    psc.engage(limits, z, v, a, q, x)
    psc.set_depth_goal(traj.z_target, x)
    row = plant.row.copy()
    row[PROPULSION + MOTOR_DEAD_BAND] = 0.0
    log = np.empty((steps, len(CSV_COLUMNS)))
    fly_psc(t_start_s, z, v, a, loop_dt, steps, substeps, q, x, thrust.max_n, thrust.min_n, row, plant.start_state(),
            power.table, log)
    return SimResult(traj, *(log[:, j].copy() for j in range(len(CSV_COLUMNS))), controller="ardusub")


def simulate_dive(config: Config, target_m: float, start_m: float = 0.0, start_velocity_mps: float = 0.0,
                  duration_s: float | None = None, plant: PlantParams | None = None) -> SimResult:
    """Plan with the configured planner and fly it offline with the configured controller (controller.kind);
    duration defaults to the plan's arrival + settle_time, plant to the configuration's (ideal thrusters)."""
    traj = plan(start_m, start_velocity_mps, target_m, config.vehicle(), config.thrust(), config.planner())
    sim = config["simulate"]
    duration = traj.duration + sim["settle_time"] if duration_s is None else duration_s
    if not (math.isfinite(duration) and duration > 0.0):
        raise PlanError(f"duration must be a positive number of seconds, got {duration!r}")
    plant = plant_from_config(config) if plant is None else plant
    if config["controller"]["kind"] == "ardusub":
        return simulate_psc(traj, config.psc(), config.psc_limits(), config.thrust(), config.power(), plant,
                            sim["dt"], duration)
    return simulate(traj, config.vehicle(), config.controller(), config.thrust(), config.power(), plant, sim["dt"],
                    duration)
