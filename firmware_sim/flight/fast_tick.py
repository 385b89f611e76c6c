"""A fast-loop tick that is nothing but arithmetic, compiled: what Autopilot.tick computes when no Python task,
message, mode change or SMC warning is due, on the autopilot's numbers as a float row.

Autopilot.quiet_window says when the next ticks are such ticks and hands out their row (STATE_FIELDS) and
settings (SETTING_FIELDS); a shell runs fast_tick on each (uvsitl.sitl.fast_loop, with the plant between) and
gives the row back to Autopilot.absorb_span. fast_tick calls the kernels the per-tick path calls (the
estimator's follow_reading or, for readings with an accelerometer, inertial_update, the battery's drain, the
plan's reference, the SMC's smc_law) in its order, so the two give the same numbers bit for bit. It refuses
a tick, leaving the row as it was, whenever the per-tick path would do more than that arithmetic: an
unhealthy reading, the arrival at the goal, the SMC output at a thrust bound or |s| beyond phi (SmcWatch's
conditions), a non-finite thrust.

A tick at which the scheduled tasks are due is run too, its row after the sensors (what those tasks read)
kept as a checkpoint: Autopilot.absorb_span runs the tasks there afterwards and, should one act (a failsafe),
finishes that tick in Python and voids the ticks after it.
"""

from __future__ import annotations

import math

import numpy as np

from firmware_sim.estimation.battery import drain
from firmware_sim.estimation.depth_estimate import follow_reading, pressure_depth_m
from firmware_sim.control.energy import PowerTable
from firmware_sim.estimation.inertial_nav import inertial_update
from firmware_sim.jit import kernel
from firmware_sim.control.smc import MAX_N, MIN_N, smc_integrate, smc_law
from firmware_sim.control.trajectory import reference

STATE_FIELDS = ("time_s", "thrust_n", "depth_m", "velocity_mps", "accel_mps2", "estimate_time_s", "smoothing_dt_s",
                "smoothing", "energy_j", "consumed_mah", "current_a", "voltage_v", "z_d_m", "v_d_mps", "a_d_mps2",
                "s_mps", "pressure_pa", "correction_mps2", "sample_time_s", "smc_integral_ms", "smc_integral_time_s")
(TIME, THRUST, DEPTH, VELOCITY, ACCEL, ESTIMATE_TIME, SMOOTHING_DT, SMOOTHING, ENERGY, CONSUMED, CURRENT, VOLTAGE,
 Z_D, V_D, A_D, S, PRESSURE, CORRECTION, SAMPLE_TIME, INTEGRAL, INTEGRAL_TIME) = range(len(STATE_FIELDS))
SETTING_FIELDS = ("surface_pa", "density_kgm3", "gravity_mps2", "alpha", "beta", "accel_tau_s", "inertial", "k1",
                  "k2", "k3", "capacity_mah", "cells", "tracking", "arrive_from_s", "target_m", "tolerance_m",
                  "watch_phi_mps")
(SURFACE, DENSITY, GRAVITY, ALPHA, BETA, ACCEL_TAU, INERTIAL, K1, K2, K3, CAPACITY, CELLS, TRACKING, ARRIVE_FROM,
 TARGET, TOLERANCE, WATCH_PHI) = range(len(SETTING_FIELDS))
# the estimator's, compiled
_pressure_depth_m, _follow_reading, _inertial_update = (kernel(pressure_depth_m), kernel(follow_reading),
                                                        kernel(inertial_update))


@kernel
def fast_tick(t: float, pressure_pa: float, velocity_mps: float, accel_mps2: float, pressure_time_s: float,
              state: np.ndarray, settings: np.ndarray, table: np.ndarray, design: np.ndarray, power: PowerTable,
              checkpoint: np.ndarray, keep_checkpoint: bool) -> bool:
    """Autopilot.tick at t (s) for a reading of a pressure sample pressure_pa (Pa) taken at pressure_time_s (s)
    with, settings' inertial 1.0, the accelerometer's accel_mps2 (m/s^2), else a perfect velocity_mps (m/s).

    Battery drain of the last thrust since the last tick, the estimate, then, tracking, the reference of
    table at t and the SMC (Eq. 44, design a smc_design row) or, disarmed, no thrust. True when done (state
    updated, and with keep_checkpoint the row after the sensors in checkpoint); False, state untouched, when
    the tick needs the per-tick path (see the module docstring).
    """
    inertial = settings[INERTIAL] == 1.0
    if not (math.isfinite(pressure_pa) and math.isfinite(accel_mps2 if inertial else velocity_mps)):
        return False
    measured = _pressure_depth_m(pressure_pa, settings[SURFACE], settings[DENSITY], settings[GRAVITY])
    smoothing_dt, smoothing, correction = state[SMOOTHING_DT], state[SMOOTHING], state[CORRECTION]
    if inertial:
        depth, velocity, accel, correction, est_t, sample_t = _inertial_update(
            state[DEPTH], state[VELOCITY], state[ACCEL], correction, state[ESTIMATE_TIME], state[SAMPLE_TIME], t,
            accel_mps2, measured, pressure_time_s, settings[K1], settings[K2], settings[K3])
    else:
        depth, velocity, accel, est_t, smoothing_dt, smoothing = _follow_reading(
            state[DEPTH], state[VELOCITY], state[ACCEL], state[ESTIMATE_TIME], smoothing_dt, smoothing, t,
            measured, velocity_mps, True, settings[ALPHA], settings[BETA], settings[ACCEL_TAU])
        sample_t = pressure_time_s
    energy, consumed, current, voltage = state[ENERGY], state[CONSUMED], state[CURRENT], state[VOLTAGE]
    if t > state[TIME]:
        energy, consumed, current, voltage = drain(energy, consumed, voltage, state[THRUST], t - state[TIME],
                                                   settings[CAPACITY], int(settings[CELLS]), power)
    u = 0.0
    z_d, v_d, a_d, s = state[Z_D], state[V_D], state[A_D], state[S]
    integral, integral_t = state[INTEGRAL], state[INTEGRAL_TIME]
    if settings[TRACKING] == 1.0:
        if t >= settings[ARRIVE_FROM] and abs(depth - settings[TARGET]) <= settings[TOLERANCE]:
            return False
        z_d, v_d, a_d = reference(table, t)
        integral = smc_integrate(integral, depth - z_d, 0.0 if math.isnan(integral_t) else t - integral_t, design)
        integral_t = t
        u, s, _ = smc_law(depth, velocity, z_d, v_d, a_d, integral, design)
        if not (design[MIN_N] < u < design[MAX_N]) or abs(s) > settings[WATCH_PHI]:
            return False
    state[TIME], state[PRESSURE] = t, pressure_pa
    state[DEPTH], state[VELOCITY], state[ACCEL] = depth, velocity, accel
    state[ESTIMATE_TIME], state[SMOOTHING_DT], state[SMOOTHING] = est_t, smoothing_dt, smoothing
    state[CORRECTION], state[SAMPLE_TIME] = correction, sample_t
    state[ENERGY], state[CONSUMED], state[CURRENT], state[VOLTAGE] = energy, consumed, current, voltage
    if keep_checkpoint:  # the sensors read; the thrust and the reference still the last tick's
        for i in range(state.size):  # not a slice assignment: numba compiles its shape-mismatch message for one
            checkpoint[i] = state[i]
    state[THRUST], state[Z_D], state[V_D], state[A_D], state[S] = u, z_d, v_d, a_d, s
    state[INTEGRAL], state[INTEGRAL_TIME] = integral, integral_t
    return True
