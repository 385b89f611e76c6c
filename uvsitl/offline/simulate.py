"""Offline closed loop: planner reference, SMC and plant at one fixed step, as in the paper's Fig. 3; or, with
controller.kind ardusub, ArduSub's depth controller (firmware_sim.control.ardusub_psc) on the same plant.

The SMC sees the plant's true depth and velocity (no sensor model) and runs every step; the
plant integrates with RK4 under the thrust held over the step: the command itself (ideal thrusters) or what the
row's T200s give for it (uvsitl.world.propulsion, their state carried in the vehicle's state row). A whole dive is one call
of the compiled kernel fly_dive; the Monte-Carlo engine runs its fly_group on groups of its vehicles. ArduSub's
controller runs at its own 400 Hz loop, the plant stepped within each loop at no more than simulate.dt (fly_psc),
seeing the depth as ArduSub does in ArduPilot's SITL (firmware_sim.estimation.ardusub_depth) or the truth.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from firmware_sim.control import ardusub_psc as psc
from firmware_sim.control.ardusub_psc import MANUAL_THROTTLE_IN, STATE, guided_step, wpnav_hold_step
from firmware_sim.control.energy import PowerModel, PowerTable, electrical_power_w, tabulated
from firmware_sim.control.planner import plan
from firmware_sim.control.smc import DESIGN, smc_design, smc_integrate, smc_law
from firmware_sim.control.trajectory import REFERENCE, SEGMENT, Trajectory, sample_grid
from firmware_sim.errors import PlanError
from firmware_sim.estimation.ardusub_depth import ArduSubDepth, estimate_step, start_estimate
from firmware_sim.jit import VECTOR_WIDTH, kernel
from firmware_sim.layout import layout
from firmware_sim.model import ControllerConfig, ThrustConfig, VehicleModel
from uvsitl.config import Config
from uvsitl.world.build import plant_from_config
from uvsitl.world.plant import PLANT, WAVES, PlantParams, integrate, surface_acceleration, surface_step
from uvsitl.world.propulsion import PLANT_STATE, PROPULSION, PlantState, open_circuit_v, propulsion_step


class Step(NamedTuple):
    """One step of a run as fly_dive logs it (a LOG row; SimResult's series, a field a column), SI units."""

    t: float
    z: float
    v: float
    a: float
    z_d: float
    v_d: float
    a_d: float
    thrust: float
    s: float
    energy_j: float           # through this step


class Outcome(NamedTuple):
    """One run's figures as fly_group leaves them (an OUTCOME row; uvsitl.offline.montecarlo.Outcomes says each)."""

    arrival_time_s: float
    peak_depth_error_m: float
    peak_thrust_n: float
    energy_j: float
    saturated: float
    overshoot_m: float
    hold_error_m: float
    hold_rms_m: float


LOG = layout(Step)
OUTCOME = layout(Outcome)
LOG_SIZE = LOG.size  # for the kernels, which read a layout's members only
CSV_NAMES = {"thrust": "U"}  # the CSV's column of a log field named otherwise (the paper's symbol)
CSV_COLUMNS = tuple(CSV_NAMES.get(name, name) for name in LOG.names)


@dataclass(frozen=True)
class SimResult:
    """Time series of one closed-loop run (SI units, one row per step, the fields of Step) and its reference: the
    EET plan the SMC tracks (z_d, v_d, a_d its samples) or, controller ardusub, the plan the SMC would fly for the
    same dive, the arrival it is judged against, while z_d, v_d, a_d are ArduSub's own shaped path and s is nan."""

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
        cols = [getattr(self, name) for name in LOG.names]
        with open(path, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(CSV_COLUMNS)
            writer.writerows(zip(*(c.tolist() for c in cols), strict=True))


class Lane(NamedTuple):
    """A vehicle's state in fly_lanes (a LANE row, laid out field by field over the lanes: at)."""

    z: float                  # m
    v: float                  # m/s
    energy_j: float
    peak_error_m: float
    peak_thrust_n: float
    saturated: float          # 1.0 once U reached a bound
    last_outside: float       # the last step with |z - z_target| > tolerance (-1: none)
    overshoot_m: float
    hold_error_m: float       # -1 until a step holds
    smc_integral_ms: float
    hold_square_m2: float
    hold_steps: float
    plant_state: PlantState   # the thrusters' and battery's


LANE = layout(Lane)
LANE_SIZE = LANE.size
LANES = 16  # vehicles fly_lanes steps together: four AVX2 vectors of four (fewer than 16, LLVM vectorises no loop
# that needs run-time alias checks)


@kernel(inline=True)
def at(field: int, i: int) -> int:
    """Where field (of LANE) of vehicle i is in fly_lanes' state array: field by field, LANES vehicles each.
    LANES is a constant, so the compiler sees that two fields never overlap and vectorises the loop over vehicles;
    unsigned, so numba adds no check for a negative index, which would hide the bounds from the compiler."""
    return np.uintp(field * LANES + i)


@kernel
def fly_step(k: int, t: float, holding: float, ref: np.ndarray, dt: float, direction: float, states: np.ndarray,
             i: int, design: np.ndarray, plant: np.ndarray, power: PowerTable, z_target: float, tolerance_m: float,
             thrusters: bool, log: np.ndarray) -> None:
    """Step k (at t = t_start + k dt, s) of vehicle i, whose state is at(field, i) of states, updated in place.

    The SMC thrust (Eqs. 38-47, design from firmware_sim.control.smc.smc_design, its integral surface's int(e) grown
    by this step's error as the firmware's ticks grow it) for the reference ref[k] (a REFERENCE row) is held over an
    RK4 step of the plant row (Eqs. 37, 48-51), through its T200s when thrusters is set (their state the LANE's
    plant_state); the energy (the firmware's power model of the command), the peaks of |z - z_d| and |U|, whether U
    reached a bound and the last step with |z - z_target| > tolerance_m are kept, and before the step how far z is
    past z_target in the dive's direction (+1 down, -1 up) and, holding (1.0 from the planned arrival on, else 0.0),
    |z - z_d| and its square. log, if it has rows, gets row k (a LOG row). Every choice per vehicle is a select, not
    a jump, so a loop over vehicles vectorises.
    """
    z, v = states[at(LANE.z, i)], states[at(LANE.v, i)]
    z_d, v_d, a_d = ref[k, REFERENCE.z_d], ref[k, REFERENCE.v_d], ref[k, REFERENCE.a_d]
    states[at(LANE.overshoot_m, i)] = max(states[at(LANE.overshoot_m, i)], direction * (z - z_target))
    held = states[at(LANE.hold_error_m, i)]
    states[at(LANE.hold_error_m, i)] = max(held, abs(z - z_d)) if holding else held
    states[at(LANE.hold_square_m2, i)] += holding * (z - z_d) * (z - z_d)
    states[at(LANE.hold_steps, i)] += holding
    integral = smc_integrate(states[at(LANE.smc_integral_ms, i)], z - z_d, dt if k > 0 else 0.0,
                             design)  # as the firmware's
    states[at(LANE.smc_integral_ms, i)] = integral
    u, s, _ = smc_law(z, v, z_d, v_d, a_d, integral, design)
    states[at(LANE.energy_j, i)] += electrical_power_w(u, power) * dt
    states[at(LANE.peak_error_m, i)] = max(states[at(LANE.peak_error_m, i)], abs(z - z_d))
    states[at(LANE.peak_thrust_n, i)] = max(states[at(LANE.peak_thrust_n, i)], abs(u))
    saturated, outside = states[at(LANE.saturated, i)], states[at(LANE.last_outside, i)]
    states[at(LANE.saturated, i)] = 1.0 if u <= design[DESIGN.min_n] or u >= design[DESIGN.max_n] else saturated
    states[at(LANE.last_outside, i)] = k if abs(z - z_target) > tolerance_m else outside
    given = u
    if thrusters:
        given = propulsion_step(u, dt, states[at(LANE.plant_state, i)::LANES], plant[PLANT.propulsion:WAVES])
    if log.shape[0]:
        log[k, LOG.t], log[k, LOG.z], log[k, LOG.v] = t, z, v
        log[k, LOG.z_d], log[k, LOG.v_d], log[k, LOG.a_d] = z_d, v_d, a_d
        log[k, LOG.a], log[k, LOG.thrust], log[k, LOG.s] = surface_acceleration(t, z, v, given, plant), u, s
        log[k, LOG.energy_j] = states[at(LANE.energy_j, i)]
    states[at(LANE.z, i)], states[at(LANE.v, i)] = surface_step(t, z, v, given, dt, plant)


@kernel(counted=False, vector_width=VECTOR_WIDTH)
def fly_lanes(ref: np.ndarray, t_start: float, dt: float, direction: float, design: np.ndarray, columns: np.ndarray,
              power: PowerTable, z_target: float, tolerance_m: float, t_hold_s: float, states: np.ndarray,
              log: np.ndarray) -> None:
    """fly_group's steps for LANES vehicles with no waves, T200s, log (log is empty) or power law: vehicle i's plant
    is columns[:, i], its state at(field, i) of states; through every row of ref, the hold figures kept from
    t_hold_s (s) on, direction +1 for a dive down and -1 up. All LANES lanes are stepped (those past the group's
    runs copy a real one) in a loop of constant length, which the compiler vectorises."""
    plain = columns.shape[0] == WAVES and log.shape[0] == 0 and tabulated(power)  # as fly_group sends them
    for k in range(ref.shape[0]):
        t = t_start + dt * k
        holding = 1.0 if t >= t_hold_s else 0.0
        if plain:  # said here, in the loop, LLVM drops the other cases' branches from it and vectorises it
            for i in range(LANES):
                fly_step(k, t, holding, ref, dt, direction, states, i, design, columns[:, np.uintp(i)], power,
                         z_target, tolerance_m, False, log)


@kernel(counted=False, flatten=True)
def fly_alone(ref: np.ndarray, t_start: float, dt: float, direction: float, design: np.ndarray, plant: np.ndarray,
              power: PowerTable, z_target: float, tolerance_m: float, t_hold_s: float, thrusters: bool,
              states: np.ndarray, i: int, log: np.ndarray) -> None:
    """fly_lanes' steps for vehicle i of states alone, its plant row plant (T200s if thrusters), into log if it
    has rows: one vehicle (simulate), or one whose steps no vector loop takes (waves, T200s, the power law)."""
    for k in range(ref.shape[0]):
        t = t_start + dt * k
        fly_step(k, t, 1.0 if t >= t_hold_s else 0.0, ref, dt, direction, states, i, design, plant, power, z_target,
                 tolerance_m, thrusters, log)


@kernel
def start_lane(states: np.ndarray, i: int, plant: np.ndarray, z0: float, v0: float) -> None:
    """Vehicle i of states (zeroed, at(field, i)) at rest at (z0 m, v0 m/s) with plant row plant's battery."""
    q = PLANT.propulsion  # where a plant row's propulsion (PROPULSION) starts
    states[at(LANE.z, i)], states[at(LANE.v, i)], states[at(LANE.last_outside, i)] = z0, v0, -1.0
    states[at(LANE.hold_error_m, i)] = -1.0
    states[at(LANE.plant_state + PLANT_STATE.charge, i)] = plant[q + PROPULSION.charge]
    states[at(LANE.plant_state + PLANT_STATE.voltage_v, i)] = open_circuit_v(plant[q + PROPULSION.charge],
                                                                            plant[q + PROPULSION.cells])


@kernel
def fly_group(ref: np.ndarray, t_start: float, dt: float, z0: float, v0: float, design: np.ndarray,
              plants: np.ndarray, power: PowerTable, z_target: float, tolerance_m: float, t_hold_s: float,
              out: np.ndarray, log: np.ndarray) -> None:
    """Fly each plant row of plants from (z0 m, v0 m/s) along ref, one row (z_d, v_d, a_d) per step of dt (s).

    LANES vehicles at a time advance step by step together, their states and plants a column each (structure
    of arrays), so the processor's vector unit runs four at once (fly_lanes); with waves, T200s, a log or the
    power law, one after another (fly_alone). The rows share their propulsion (as
    uvsitl.offline.montecarlo.draw_plants makes them): the first row's says whether they have T200s.
    out[i] gets plant i's OUTCOME row: the first time after which |z - z_target| stays within tolerance_m
    (nan: never), max |z - z_d| (m), max |U| (N), the electrical energy (J), 1.0 if U ever reached a bound,
    how far z went past z_target in the direction of the dive (m, >= 0), max |z - z_d| over the steps
    at t >= t_hold_s (m, the planned arrival: SimResult.summary's steady error; nan when no step is there) and
    over the same steps the RMS sqrt(mean (z - z_d)^2) (m, nan likewise).
    """
    q = PLANT.propulsion  # where a plant row's propulsion (PROPULSION) starts
    steps, thrusters = ref.shape[0], plants[0, q + PROPULSION.thrusters] > 0.0
    direction = 1.0 if z_target >= z0 else -1.0
    plain = plants.shape[1] == WAVES and not thrusters and log.shape[0] == 0 and tabulated(power)
    for lo in range(0, plants.shape[0], LANES):
        runs = min(LANES, plants.shape[0] - lo)
        columns = np.empty((plants.shape[1], LANES))
        states = np.zeros(LANE_SIZE * LANES)
        for i in range(LANES):
            row = plants[lo + min(i, runs - 1)]
            for field in range(row.size):  # not columns[:, i] = row: numba compiles its shape-mismatch message
                columns[field, i] = row[field]
            start_lane(states, i, row, z0, v0)
        if plain:
            fly_lanes(ref, t_start, dt, direction, design, columns, power, z_target, tolerance_m, t_hold_s, states,
                      log)
        else:
            for i in range(runs):
                fly_alone(ref, t_start, dt, direction, design, plants[lo + i], power, z_target, tolerance_m,
                          t_hold_s, thrusters, states, i, log)
        for i in range(runs):
            o = out[lo + i]
            after = states[at(LANE.last_outside, i)] + 1.0
            o[OUTCOME.arrival_time_s] = t_start + dt * after if after < steps else math.nan
            o[OUTCOME.peak_depth_error_m] = states[at(LANE.peak_error_m, i)]
            o[OUTCOME.peak_thrust_n] = states[at(LANE.peak_thrust_n, i)]
            o[OUTCOME.energy_j] = states[at(LANE.energy_j, i)]
            o[OUTCOME.saturated] = states[at(LANE.saturated, i)]
            o[OUTCOME.overshoot_m] = states[at(LANE.overshoot_m, i)]
            hold_error = states[at(LANE.hold_error_m, i)]
            o[OUTCOME.hold_error_m] = hold_error if hold_error >= 0.0 else math.nan
            held = states[at(LANE.hold_steps, i)]
            o[OUTCOME.hold_rms_m] = math.sqrt(states[at(LANE.hold_square_m2, i)] / held) if held > 0.0 else math.nan


@kernel
def fly_dive(table: np.ndarray, t_start: float, dt: float, design: np.ndarray, plant: np.ndarray, power: PowerTable,
             ref: np.ndarray, states: np.ndarray, log: np.ndarray) -> None:
    """Fly a trajectory's table from its start state for a step of dt (s) per row of ref with one plant row, into
    log (as many rows): what fly_group does for one vehicle, less the lanes (one vehicle needs none, nor their
    compile). The caller allocates ref (filled here with a REFERENCE row a step) and states (zeros, LANE_SIZE *
    LANES): a kernel that allocates loads numba's array constructors with it (~35 ms of every `uvsitl simulate`)."""
    z0 = table[0, SEGMENT.z_start]
    sample_grid(table, t_start, dt, ref)
    start_lane(states, 0, plant, z0, table[0, SEGMENT.v_start])
    fly_alone(ref, t_start, dt, 1.0 if 0.0 >= z0 else -1.0, design, plant, power, 0.0, 0.0, math.inf,
              plant[PLANT.propulsion + PROPULSION.thrusters] > 0.0, states, 0, log)


def simulate(traj: Trajectory, vehicle: VehicleModel, ctrl: ControllerConfig, thrust: ThrustConfig,
             power: PowerModel, plant: PlantParams, dt: float, duration: float) -> SimResult:
    """Fly traj from its start state for duration s of simulated time at step dt s (one call of fly_dive)."""
    steps = int(round(duration / dt)) + 1
    log = np.empty((steps, LOG.size))
    fly_dive(traj.table, traj.t_start, dt, smc_design(vehicle, ctrl, thrust), plant.row, power.table,
             np.empty((steps, REFERENCE.size)), np.zeros(LANE_SIZE * LANES), log)
    return SimResult(traj, **{name: log[:, j].copy() for name, j in LOG._asdict().items()})


@kernel
def fly_psc(t_start: float, z: float, v: float, a: float, stop_m: float, loop_dt: float, steps: int, substeps: int,
            q: np.ndarray, x: np.ndarray, max_n: float, min_n: float, plant: np.ndarray, plant_state: np.ndarray,
            power: PowerTable, sensing: np.ndarray, estimate: np.ndarray,
            log: np.ndarray) -> tuple[float, float, float]:
    """steps fast loops of loop_dt (s) of ArduSub's GUIDED from t_start (s, the plant's clock), depth z (m), rate
    v (m/s) and acceleration a (m/s^2): towards the goal in x, or, with stop_m the stopping point's z (m, up
    positive; nan: fly to the goal), holding it before a goal comes (wpnav_hold_step); into log (a LOG row a loop).
    Each loop the controller (parameter row q, state row x, engaged) sees the true acceleration and, with an
    estimate row (ardusub_depth's ESTIMATE, its settings row sensing), ArduSub's SITL depth and rate (the truth
    with an empty estimate row), and gives the force held over the loop's substeps RK4 steps of the plant row (its
    T200s' state plant_state); z_d, v_d, a_d are the controller's desired path (down positive), s nan, the energy
    the power model's through the loop. The plant's (z m, v m/s, z'' m/s^2) after them."""
    energy, holding = 0.0, not math.isnan(stop_m)
    for k in range(steps):
        t = t_start + k * loop_dt
        seen_z, seen_v = (z, v) if estimate.size == 0 else estimate_step(t, z, a, sensing, estimate)
        if holding:
            u = wpnav_hold_step(stop_m, seen_z, seen_v, a, loop_dt, max_n, min_n, q, x)
        else:
            u = guided_step(seen_z, seen_v, a, loop_dt, max_n, min_n, q, x)
        energy += electrical_power_w(u, power) * loop_dt
        log[k, LOG.t], log[k, LOG.z], log[k, LOG.v], log[k, LOG.a] = t, z, v, a
        log[k, LOG.z_d], log[k, LOG.v_d] = -x[STATE.pos_desired], -x[STATE.vel_desired]
        log[k, LOG.a_d] = -x[STATE.accel_desired]
        log[k, LOG.thrust], log[k, LOG.s], log[k, LOG.energy_j] = u, math.nan, energy
        z, v, a = integrate(t, z, v, u, loop_dt / substeps, substeps, plant, plant_state)
    return z, v, a


@dataclass(frozen=True)
class GuidedEntry:
    """GUIDED entered held_s (s) before its goal, the vehicle then at depth_m (m, down) and velocity_mps (m/s), from
    a mode that left the attitude controller's throttle at throttle_in (0..1; MANUAL's 0, the motors driven around
    it): ArduSub initialises its controller there, holds the stopping point (AC_WPNav) until the goal, and the goal
    initialises it again from that hold (guided_posvel_control_start)."""

    depth_m: float
    velocity_mps: float
    held_s: float
    throttle_in: float = MANUAL_THROTTLE_IN

    def __post_init__(self) -> None:
        if not (math.isfinite(self.held_s) and self.held_s >= 0.0):
            raise ValueError(f"held_s must be a finite number of seconds >= 0, got {self.held_s!r}")


def simulate_psc(traj: Trajectory, params: psc.PscParams, limits: psc.SpeedLimits, thrust: ThrustConfig,
                 power: PowerModel, plant: PlantParams, dt: float, duration: float, t_start_s: float = 0.0,
                 sensing: ArduSubDepth | None = None, entry: GuidedEntry | None = None) -> SimResult:
    """ArduSub's depth controller flying traj's dive (its start, its target; traj stays the reference) for
    duration s at its 400 Hz loop, the plant stepped at no more than dt s (one call of fly_psc), from t_start_s on
    the plant's clock (its waves and gusts; the result's t is on that clock), seeing the depth as ArduSub's SITL
    does under sensing (firmware_sim.estimation.ardusub_depth; None: the truth). With entry, the plant starts at
    GUIDED's entry, before t_start_s, and the goal comes at t_start_s (GuidedEntry); the result starts at the goal.
    The T200s of the plant, if any, get ArduSub's PWM for the thrust exactly: no motor dead-band step (ArduSub has
    none)."""
    loop_dt = 1.0 / psc.LOOP_HZ
    steps, substeps = int(round(duration / loop_dt)) + 1, max(1, math.ceil(loop_dt / dt - 1e-9))
    q = params.row()
    x = psc.new_state(q)
    row = plant.row.copy()
    row[PLANT.propulsion + PROPULSION.motor_dead_band_us] = 0.0
    plant_state = plant.start_state()
    settings = np.empty(0) if sensing is None else sensing.row()
    if entry is None:
        z, v = traj.table[0, SEGMENT.z_start], traj.table[0, SEGMENT.v_start]
        a = surface_acceleration(t_start_s, z, v, 0.0, plant.row)
        psc.engage(limits, z, v, a, q, x)
        estimate = np.empty(0) if sensing is None else start_estimate(t_start_s, z, v, sensing)
    else:
        z, v, a, estimate = _hold_from_entry(entry, t_start_s, loop_dt, substeps, limits, thrust, power, row,
                                             plant_state, sensing, settings, q, x)
    psc.set_depth_goal(traj.z_target, x)
    log = np.empty((steps, LOG.size))
    fly_psc(t_start_s, z, v, a, math.nan, loop_dt, steps, substeps, q, x, thrust.max_n, thrust.min_n, row,
            plant_state, power.table, settings, estimate, log)
    return SimResult(traj, **{name: log[:, j].copy() for name, j in LOG._asdict().items()}, controller="ardusub")


def _hold_from_entry(entry: GuidedEntry, goal_s: float, loop_dt: float, substeps: int, limits: psc.SpeedLimits,
                     thrust: ThrustConfig, power: PowerModel, row: np.ndarray, plant_state: np.ndarray,
                     sensing: ArduSubDepth | None, settings: np.ndarray, q: np.ndarray,
                     x: np.ndarray) -> tuple[float, float, float, np.ndarray]:
    """simulate_psc's GUIDED from entry's entry until goal_s (whole loops): the controller initialised on what
    ArduSub sees there with entry's throttle, the stopping point held, then initialised again on what it sees at
    goal_s with the hold's throttle (entry's, when the goal came before a loop of the hold); the plant's (z, v, z'')
    and the estimate row (empty without sensing) at goal_s."""
    holds = int(round(entry.held_s / loop_dt))
    entered_s = goal_s - holds * loop_dt
    z, v = entry.depth_m, entry.velocity_mps
    a = surface_acceleration(entered_s, z, v, 0.0, row)
    estimate = np.empty(0) if sensing is None else start_estimate(entered_s, z, v, sensing)

    def seen(t: float) -> tuple[float, float]:
        return (z, v) if sensing is None else estimate_step(t, z, a, settings, estimate)

    throttle = entry.throttle_in
    if holds:
        seen_z, seen_v = seen(entered_s)
        _engage_from(throttle, limits, seen_z, seen_v, a, q, x)
        stop_m = psc.stopping_point(seen_z, seen_v, q, x)
        z, v, a = fly_psc(entered_s, z, v, a, stop_m, loop_dt, holds, substeps, q, x, thrust.max_n, thrust.min_n, row,
                          plant_state, power.table, settings, estimate, np.empty((holds, LOG.size)))
        throttle = x[STATE.throttle_in]  # the hold's, which the attitude controller and the motors now share
    seen_z, seen_v = seen(goal_s)
    _engage_from(throttle, limits, seen_z, seen_v, a, q, x)
    return z, v, a, estimate


def _engage_from(throttle: float, limits: psc.SpeedLimits, z: float, v: float, a: float, q: np.ndarray,
                 x: np.ndarray) -> None:
    """psc.engage with the attitude controller's throttle at throttle (0..1, the integrator's start), the motors'
    (x's) kept: after MANUAL the two differ, the motors at its neutral."""
    motors = x[STATE.throttle_in]
    x[STATE.throttle_in] = throttle
    psc.engage(limits, z, v, a, q, x)
    x[STATE.throttle_in] = motors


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
                            sim["dt"], duration, sensing=config.ardusub_depth())
    return simulate(traj, config.vehicle(), config.controller(), config.thrust(), config.power(), plant, sim["dt"],
                    duration)
