"""A fast-loop tick that is nothing but arithmetic, compiled: what Autopilot.tick computes when no Python task,
message, mode change or SMC warning is due, on the autopilot's numbers as a float row.

Autopilot.quiet_window says when the next ticks are such ticks and hands out their state row (SpanState, laid out
as SPAN) and settings (SpanSettings, SETTINGS) with the plan's, the SMC's, the power model's and ArduSub's
controller's parameters' rows, the one of the controller that does not fly None (a
firmware_sim.flight.spans.QuietWindow); a shell runs fast_tick on each (uvsitl.sitl.fast_loop, with the plant
between) and gives the row back to Autopilot.absorb_span. fast_tick calls the kernels the per-tick path calls (the
estimator's follow_reading or, for readings with an accelerometer, inertial_update, the battery's drain, then
the depth controller: the plan's reference and the SMC's smc_law, or ArduSub's controller's guided_step or
althold_step on its state row, carried in the span's) in its order, so the two give the same numbers bit for
bit. It refuses a tick, leaving the row as it was, whenever the per-tick path would do more than that
arithmetic: an unhealthy reading, the arrival at the goal, the SMC output at a thrust bound or |s| beyond phi
(SmcWatch's conditions), a non-finite SMC thrust.

A tick at which the scheduled tasks are due is run too, its row after the sensors (what those tasks read)
kept as a checkpoint: Autopilot.absorb_span runs the tasks there afterwards and, should one act (a failsafe),
finishes that tick in Python and voids the ticks after it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from firmware_sim.control.ardusub_psc import STATE, PscState, althold_step, guided_step
from firmware_sim.control.energy import PowerTable
from firmware_sim.control.smc import DESIGN, smc_integrate, smc_law
from firmware_sim.control.trajectory import reference
from firmware_sim.estimation.battery import drain
from firmware_sim.estimation.depth_estimate import (FILTER, FILTER_SETTINGS, FilterSettings, FilterState,
                                                    follow_reading, pressure_depth_m)
from firmware_sim.estimation.inertial_nav import GAINS, compiled_inertial_update
from firmware_sim.jit import kernel
from firmware_sim.layout import layout


class SpanState(NamedTuple):
    """The firmware's numbers fast_tick carries from tick to tick (its state row, SPAN)."""

    time_s: float                # the last tick's
    thrust_n: float              # its command
    estimate: FilterState        # the depth estimator's filters
    energy_j: float              # the battery's
    consumed_mah: float
    current_a: float
    voltage_v: float
    z_d_m: float                 # the reference the last tick tracked, and its sliding variable
    v_d_mps: float
    a_d_mps2: float
    s_mps: float
    pressure_pa: float           # the last reading's
    smc_integral_ms: float       # the SMC's int(e) and when it last grew (Autopilot.smc_integral)
    smc_integral_time_s: float
    psc_last_s: float            # ArduSub's controller: when it last ran and its step dt (s) (PscTracking's)
    psc_period_s: float
    psc: PscState                # its state row (STATE; the SMC's spans carry it untouched)


class SpanSettings(NamedTuple):
    """What fast_tick reads but never changes (its settings row, SETTINGS), made again when one of them changes."""

    filter: FilterSettings       # the depth estimator's constants
    capacity_mah: float          # BATT_CAPACITY
    cells: int                   # the battery's cells in series
    tracking: bool               # armed, tracking the plan (else no thrust)
    arrive_from_s: float         # the plan's arrival, from which a tick at the target needs tick() (inf: none)
    target_m: float              # the goal's depth and how near counts as there (m)
    tolerance_m: float
    watch_phi_mps: float         # SmcWatch's |s| bound (inf: none)
    psc_holds: bool              # ArduSub's controller holds a climb rate of 0 (althold_step), else flies to its
                                 # goal (guided_step)


SPAN = layout(SpanState)
SETTINGS = layout(SpanSettings)
# where ArduSub's controller's row is in SPAN (numba reads a global tuple's ints as constants, not a layout's size)
PSC_STATE = (SPAN.psc, SPAN.psc + STATE.size)


# the estimator's, compiled
_pressure_depth_m, _follow_reading = kernel(pressure_depth_m), kernel(follow_reading)


@kernel
def fast_tick(t: float, pressure_pa: float, velocity_mps: float, accel_mps2: float, pressure_time_s: float,
              state: np.ndarray, settings: np.ndarray, table: np.ndarray | None, design: np.ndarray,
              power: PowerTable, psc: np.ndarray | None, checkpoint: np.ndarray, keep_checkpoint: bool) -> bool:
    """Autopilot.tick at t (s) for a reading of a pressure sample pressure_pa (Pa) taken at pressure_time_s (s)
    with, the estimate inertial, the accelerometer's accel_mps2 (m/s^2), else a perfect velocity_mps (m/s), on the
    rows state (SPAN) and settings (SETTINGS) of a QuietWindow (the rows one by one: a tuple of arrays handed to a
    kernel costs their reference counts, every tick).

    Battery drain of the last thrust since the last tick, the estimate, then, tracking, the reference of the
    plan's table at t and the SMC (Eq. 44, design a smc_design row), or ArduSub's controller's step on its
    parameters psc (a PSC row) within design's thrust bounds, or, disarmed, no thrust. True when done (state
    updated, and with keep_checkpoint the row after the sensors in checkpoint's first SPAN.size); False, state
    untouched, when the tick needs the per-tick path (see the module docstring).

    Of table and psc the controller that does not fly has None, the vehicle's whole run: numba drops a branch on
    an argument's being None before typing, so a compile (this kernel's, and its callers' for these types) holds
    one controller's kernels, not both, and a first run compiles only its own.
    """
    e, f = SPAN.estimate, SETTINGS.filter  # where the estimator's filters (FILTER) and constants start
    g = f + FILTER_SETTINGS.gains
    inertial = settings[f + FILTER_SETTINGS.inertial] == 1.0
    if not (math.isfinite(pressure_pa) and math.isfinite(accel_mps2 if inertial else velocity_mps)):
        return False
    measured = _pressure_depth_m(pressure_pa, settings[f + FILTER_SETTINGS.surface_pa],
                                 settings[f + FILTER_SETTINGS.density_kgm3], settings[f + FILTER_SETTINGS.gravity_mps2])
    smoothing_dt, smoothing = state[e + FILTER.smoothing_dt_s], state[e + FILTER.smoothing]
    correction = state[e + FILTER.correction_mps2]
    if inertial:
        depth, velocity, accel, correction, est_t, sample_t = compiled_inertial_update(
            state[e + FILTER.depth_m], state[e + FILTER.velocity_mps], state[e + FILTER.accel_mps2], correction,
            state[e + FILTER.time_s], state[e + FILTER.sample_time_s], t, accel_mps2, measured, pressure_time_s,
            settings[g + GAINS.k1], settings[g + GAINS.k2], settings[g + GAINS.k3])
    else:
        depth, velocity, accel, est_t, smoothing_dt, smoothing = _follow_reading(
            state[e + FILTER.depth_m], state[e + FILTER.velocity_mps], state[e + FILTER.accel_mps2],
            state[e + FILTER.time_s], smoothing_dt, smoothing, t, measured, velocity_mps, True,
            settings[f + FILTER_SETTINGS.alpha], settings[f + FILTER_SETTINGS.beta],
            settings[f + FILTER_SETTINGS.accel_tau_s])
        sample_t = pressure_time_s
    energy, consumed = state[SPAN.energy_j], state[SPAN.consumed_mah]
    current, voltage = state[SPAN.current_a], state[SPAN.voltage_v]
    if t > state[SPAN.time_s]:
        energy, consumed, current, voltage = drain(energy, consumed, voltage, state[SPAN.thrust_n],
                                                   t - state[SPAN.time_s], settings[SETTINGS.capacity_mah],
                                                   int(settings[SETTINGS.cells]), power)
    u = 0.0
    z_d, v_d, a_d, s = state[SPAN.z_d_m], state[SPAN.v_d_mps], state[SPAN.a_d_mps2], state[SPAN.s_mps]
    integral, integral_t = state[SPAN.smc_integral_ms], state[SPAN.smc_integral_time_s]
    tracking = settings[SETTINGS.tracking] == 1.0
    if tracking:
        if t >= settings[SETTINGS.arrive_from_s] and abs(depth - settings[SETTINGS.target_m]) <= \
                settings[SETTINGS.tolerance_m]:
            return False
        if table is not None:
            z_d, v_d, a_d = reference(table, t)
            integral = smc_integrate(integral, depth - z_d, 0.0 if math.isnan(integral_t) else t - integral_t,
                                     design)
            integral_t = t
            u, s, _ = smc_law(depth, velocity, z_d, v_d, a_d, integral, design)
            if not (design[DESIGN.min_n] < u < design[DESIGN.max_n]) or abs(s) > settings[SETTINGS.watch_phi_mps]:
                return False
    state[SPAN.time_s], state[SPAN.pressure_pa] = t, pressure_pa
    state[e + FILTER.depth_m], state[e + FILTER.velocity_mps], state[e + FILTER.accel_mps2] = depth, velocity, accel
    state[e + FILTER.time_s], state[e + FILTER.smoothing_dt_s], state[e + FILTER.smoothing] = (est_t, smoothing_dt,
                                                                                                smoothing)
    state[e + FILTER.correction_mps2], state[e + FILTER.sample_time_s] = correction, sample_t
    state[SPAN.energy_j], state[SPAN.consumed_mah] = energy, consumed
    state[SPAN.current_a], state[SPAN.voltage_v] = current, voltage
    if keep_checkpoint:  # the sensors read; the thrust, the reference and ArduSub's controller still the last tick's
        for i in range(state.size):  # not a slice assignment: numba compiles its shape-mismatch message for one
            checkpoint[i] = state[i]
    if tracking and psc is not None:
        u, z_d, v_d, a_d = _psc_step(t, depth, velocity, accel, state, settings, design, psc)
        s = 0.0
    state[SPAN.thrust_n] = u
    state[SPAN.z_d_m], state[SPAN.v_d_mps], state[SPAN.a_d_mps2], state[SPAN.s_mps] = z_d, v_d, a_d, s
    state[SPAN.smc_integral_ms], state[SPAN.smc_integral_time_s] = integral, integral_t
    return True


@kernel
def _psc_step(t: float, depth: float, velocity: float, accel: float, state: np.ndarray, settings: np.ndarray,
              design: np.ndarray, q: np.ndarray) -> tuple[float, float, float, float]:
    """ArduSub's controller's tick at t (s) as PscTracking.track flies it, on the estimate (depth m, velocity m/s,
    accel m/s^2, down positive), its parameters q (PSC) and its state row in state (SPAN.psc, updated with its
    step's time): its thrust (N, + down) and the shaped path (m, m/s, m/s^2, down positive) the telemetry reports
    as the reference."""
    if t > state[SPAN.psc_last_s]:  # its step: the time since it last ran, or the last step when it runs again
        state[SPAN.psc_period_s] = t - state[SPAN.psc_last_s]
    state[SPAN.psc_last_s] = t
    dt, max_n, min_n = state[SPAN.psc_period_s], design[DESIGN.max_n], design[DESIGN.min_n]
    x = state[PSC_STATE[0]:PSC_STATE[1]]
    if settings[SETTINGS.psc_holds] == 1.0:
        u = althold_step(0.0, depth, velocity, accel, dt, max_n, min_n, q, x)
    else:
        u = guided_step(depth, velocity, accel, dt, max_n, min_n, q, x)
    return u, -x[STATE.pos_desired], -x[STATE.vel_desired], -x[STATE.accel_desired]
