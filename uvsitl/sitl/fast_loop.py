"""Many fixed-rate ticks in one compiled call: the plant between ticks, the sensors and the firmware's
arithmetic-only fast loop (firmware_sim.flight.fast_tick), from one event of the SITL's loop to the next.

The SITL's loop calls fly_quiet (through uvsitl.sitl.spans) when the autopilot's quiet_window says the coming ticks
need no Python: per tick it integrates the plant up to the tick under the last thrust (the zero-order hold of the
per-tick path, the same integrate call), reads the sensors (ideal: pressure_at and the perfect velocity; else
the Bar30's held sample and the accelerometer, uvsitl.world.sensors' functions on the noise block the per-tick
sensor reads) and runs fast_tick, until a tick fast_tick refuses, the window's end, the noise block's end,
the run's end or max_ticks. The numbers are
those of the per-tick path bit for bit: the same kernels in the same order. Ticks at which the firmware's
scheduled tasks (the failsafe checks) are due are flown speculatively: each leaves a checkpoint, at which
Autopilot.absorb_span runs those tasks afterwards; should one act, the SITL resumes from that checkpoint.
"""

from __future__ import annotations

import numpy as np

from firmware_sim.flight.spans import QuietWindow
from firmware_sim.control.energy import PowerTable
from firmware_sim.flight.fast_tick import STATE_FIELDS, THRUST, fast_tick
from firmware_sim.jit import kernel
from firmware_sim.vehicle.scheduler import due_after_s
from uvsitl.world.plant import integrate
from uvsitl.world.propulsion import PLANT_STATE_FIELDS
from uvsitl.world.sensors import (ACCEL_BIAS, ACCEL_NOISE, ATMOSPHERE, IDEAL, PRESSURE_NOISE, PRESSURE_STEP, RHO_G,
                                  DepthSensor, bar30_pressure, imu_accel, pressure_at, pressure_slot)
from uvsitl.world.timeline import US_PER_S, steps_until, tick_time_us

# the loop's, the sensor's and the scheduler's own functions, compiled here (the per-tick path runs them as Python)
_tick_time_us, _steps_until, _pressure_at = kernel(tick_time_us), kernel(steps_until), kernel(pressure_at)
_bar30_pressure, _pressure_slot, _imu_accel = kernel(bar30_pressure), kernel(pressure_slot), kernel(imu_accel)
_due_after_s = kernel(due_after_s)
# a tick whose scheduled tasks are due: the firmware's row, the plant's, the sensor's held sample (DepthSensor.held)
# and the plant's PLANT_STATE_FIELDS (thrusters, battery)
CHECKPOINT_FIELDS = (*STATE_FIELDS, "z_m", "v_mps", "a_mps2", "done_steps", "tick", "held_slot", "held_pa",
                     "held_time_s", *PLANT_STATE_FIELDS)
(CHECKPOINT_Z, CHECKPOINT_V, CHECKPOINT_A, CHECKPOINT_STEPS, CHECKPOINT_TICK, CHECKPOINT_HELD_SLOT, CHECKPOINT_HELD_PA,
 CHECKPOINT_HELD_TIME, CHECKPOINT_PLANT) = range(len(STATE_FIELDS), len(STATE_FIELDS) + 9)


@kernel(flatten=True)
def fly_quiet(k: int, max_ticks: int, until_s: float, last_us: int, ap_hz: int, phys_hz: int, done_steps: int,
              z: float, v: float, a: float, plant: np.ndarray, plant_state: np.ndarray, sensor: np.ndarray,
              held: np.ndarray,
              noise_first: int, noise: np.ndarray, state: np.ndarray, settings: np.ndarray, table: np.ndarray,
              design: np.ndarray, power: PowerTable, tasks_due: np.ndarray, task_periods: np.ndarray,
              checkpoints: np.ndarray) -> tuple[int, int, float, float, float, int]:
    """Ticks k, k + 1, ... of ap_hz with the plant (row plant, state z m, v m/s, z'' a m/s^2 after done_steps steps
    of phys_hz) between them, at most max_ticks, none at or after until_s (s) or after last_us (us). plant_state
    (the plant's PLANT_STATE_FIELDS) is advanced with the ticks run, as z and v are.

    The sensors are those of the row sensor (SENSOR_FIELDS); realistic, their held sample is held (DepthSensor.held
    as an array, updated here) and their draws are noise's rows from tick noise_first on: the ticks stop at its end.
    A tick at which a scheduled task is due (tasks_due, s, advanced here by due_after_s with task_periods as
    the Scheduler would) leaves a row of CHECKPOINT_FIELDS in checkpoints; when they are full the ticks stop
    before the next such tick. Returns (ticks run, physics steps done, z, v, a, checkpoints kept), the plant's
    state at the last tick run; state holds the firmware's after it (fast_tick's row).
    """
    dt = 1.0 / phys_hz
    ran = kept = 0
    room = checkpoints.shape[0]
    ideal = sensor[IDEAL] == 1.0
    noise_end = noise_first + noise.shape[0]
    trial = plant_state.copy()  # the plant's state at the tick being tried, kept only if fast_tick runs it
    while ran < max_ticks:
        tick = k + ran
        now_us = _tick_time_us(tick, ap_hz)
        t = now_us / US_PER_S
        first_due_s = np.inf
        for when_s in tasks_due:  # not tasks_due.min(): numba's reduction compiles for a second
            first_due_s = min(first_due_s, when_s)
        due = t >= first_due_s
        if now_us > last_us or t >= until_s or due and kept == room or not ideal and tick >= noise_end:
            break
        steps = _steps_until(now_us, phys_hz) - done_steps
        z_tick, v_tick, a_tick = z, v, a
        for j in range(trial.size):  # element by element, as below: a slice assignment compiles numba's message
            trial[j] = plant_state[j]  # for a shape mismatch, a second or two of a first run
        if steps:
            z_tick, v_tick, a_tick = integrate(done_steps * dt, z, v, state[THRUST], dt, steps, plant, trial)
        held_slot, held_pa, held_s = held[0], held[1], held[2]
        if ideal:
            pressure, accel, sampled_s = _pressure_at(z_tick, sensor[ATMOSPHERE], sensor[RHO_G]), 0.0, t
        else:
            slot = _pressure_slot(now_us)
            if slot >= 0 and slot != held_slot:
                held_slot, held_s = slot, t
                held_pa = _bar30_pressure(_pressure_at(z_tick, sensor[ATMOSPHERE], sensor[RHO_G]),
                                          sensor[PRESSURE_NOISE] * noise[tick - noise_first, 1], sensor[PRESSURE_STEP])
            pressure, sampled_s = held_pa, held_s
            accel = _imu_accel(a_tick, sensor[ACCEL_BIAS], sensor[ACCEL_NOISE], noise[tick - noise_first, 0])
        row = checkpoints[min(kept, room - 1)]
        if not fast_tick(t, pressure, v_tick, accel, sampled_s, state, settings, table, design, power, row, due):
            break
        z, v, a, done_steps = z_tick, v_tick, a_tick, done_steps + steps
        held[0], held[1], held[2] = held_slot, held_pa, held_s
        for j in range(trial.size):
            plant_state[j] = trial[j]
        if due:
            row[CHECKPOINT_Z], row[CHECKPOINT_V], row[CHECKPOINT_A] = z, v, a
            row[CHECKPOINT_STEPS], row[CHECKPOINT_TICK] = done_steps, tick
            row[CHECKPOINT_HELD_SLOT], row[CHECKPOINT_HELD_PA], row[CHECKPOINT_HELD_TIME] = held_slot, held_pa, held_s
            for j in range(plant_state.size):
                row[CHECKPOINT_PLANT + j] = plant_state[j]
            for i in range(tasks_due.size):
                if t >= tasks_due[i]:
                    tasks_due[i] = _due_after_s(t, task_periods[i])
            kept += 1
        ran += 1
    return ran, done_steps, z, v, a, kept


def fly_window(window: QuietWindow, k: int, max_ticks: int, until_s: float, last_us: int, ap_hz: int, phys_hz: int,
               done_steps: int, z: float, v: float, a: float, plant: np.ndarray, plant_state: np.ndarray,
               sensor: DepthSensor, checkpoints: np.ndarray) -> tuple[int, int, float, float, float, int]:
    """fly_quiet on the rows of an Autopilot.quiet_window, before its until_s and until_s, reading sensor (its
    noise block holding tick k; its held sample is left as after the last tick run); window.state holds the
    firmware's state after the ticks run."""
    noise_first, noise = sensor.block(k)
    held = np.array(sensor.held, dtype=float)
    out = fly_quiet(k, max_ticks, min(window.until_s, until_s), last_us, ap_hz, phys_hz, done_steps, z, v, a, plant,
                    plant_state, sensor.row, held, noise_first, noise, window.state, window.settings, window.table,
                    window.design, window.power, window.tasks_due, window.task_periods, checkpoints)
    sensor.held = held_sample(held)
    return out


def held_sample(values: np.ndarray) -> tuple[int, float, float]:
    """DepthSensor.held from its array form (slot, pressure Pa, time s), as fly_quiet and the checkpoints keep it."""
    slot, pressure, time_s = values.tolist()
    return int(slot), pressure, time_s
