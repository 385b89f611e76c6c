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

from typing import NamedTuple

import numpy as np

from firmware_sim.flight.fast_tick import SPAN, SpanState, fast_tick
from firmware_sim.flight.spans import QuietWindow
from firmware_sim.jit import kernel
from firmware_sim.layout import layout
from firmware_sim.vehicle.scheduler import due_after_s
from uvsitl.world.plant import integrate
from uvsitl.world.propulsion import PlantState
from uvsitl.world.sensors import (HELD, NOISE, SENSOR, DepthSensor, HeldSample, bar30_pressure, imu_accel,
                                  pressure_at, pressure_slot)
from uvsitl.world.timeline import US_PER_S, steps_until, tick_time_us

# the loop's, the sensor's and the scheduler's own functions, compiled here (the per-tick path runs them as Python)
_tick_time_us, _steps_until, _pressure_at = kernel(tick_time_us), kernel(steps_until), kernel(pressure_at)
_bar30_pressure, _pressure_slot, _imu_accel = kernel(bar30_pressure), kernel(pressure_slot), kernel(imu_accel)
_due_after_s = kernel(due_after_s)


class Ticks(NamedTuple):
    """The ticks a compiled span may fly: tick first of ap_hz (Hz) and on, at most max_ticks of them, none at or
    after until_s (s) or after last_us (us); the plant steps at phys_hz (Hz) between them."""

    first: int
    max_ticks: int
    until_s: float
    last_us: int
    ap_hz: int
    phys_hz: int


class Motion(NamedTuple):
    """The plant at a tick: done_steps physics steps done, depth z_m (m, down), v_mps (m/s), a_mps2 (m/s^2)."""

    done_steps: int
    z_m: float
    v_mps: float
    a_mps2: float


class Sensing(NamedTuple):
    """The sensors a span reads: their row (SENSOR), the Bar30's held sample as a HELD row (updated in place) and
    the noise block holding tick noise_first and on (uvsitl.world.sensors.noise_block, NOISE rows)."""

    row: np.ndarray
    held: np.ndarray
    noise_first: int
    noise: np.ndarray


class Checkpoint(NamedTuple):
    """A tick at which the firmware's scheduled tasks were due, as fly_quiet leaves it (a CHECKPOINT row) for
    Autopilot.absorb_span and, should the tasks act there, for the SITL to resume from."""

    span: SpanState              # the firmware's row after the sensors (first: fast_tick writes it at the start)
    motion: Motion               # the plant's
    tick: int
    held: HeldSample             # the sensor's held sample (DepthSensor.held)
    plant_state: PlantState      # the thrusters' and battery's


MOTION = layout(Motion)
CHECKPOINT = layout(Checkpoint)


@kernel(flatten=True)
def fly_quiet(ticks: tuple, plant: np.ndarray, plant_state: np.ndarray, start: tuple, sensors: tuple,
              window: tuple, checkpoints: np.ndarray) -> tuple[int, tuple[int, float, float, float], int]:
    """Fly the ticks that Ticks ticks allows, none at or after the QuietWindow window's until_s either, from the
    plant (row plant) at the Motion start; plant_state (PLANT_STATE) advances with the ticks run, as the motion does.

    Realistic, the Sensing sensors' draws are its noise block's from its first tick on: the ticks stop at its end. A
    tick at which a scheduled task is due (window.tasks_due, s, advanced here by due_after_s with window.task_periods
    as the Scheduler would) leaves a CHECKPOINT row in checkpoints; when they are full the ticks stop before the next
    such tick. Returns (ticks run, the Motion's fields at the last of them, checkpoints kept); window.state holds the
    firmware's after it (fast_tick's row). The bundles come and go as plain tuples of their fields (fly_window's
    tuple()), made bundles again here: numba's dispatch types a plain tuple in C, a NamedTuple in Python, some 8 us
    more a call, and a streaming SITL calls this a dozen times a simulated second.
    """
    ticks, start, sensors, window = Ticks(*ticks), Motion(*start), Sensing(*sensors), QuietWindow(*window)
    # the bundles' fields as locals, once: a tuple's array handed on every tick would cost its reference counts
    first, max_ticks, last_us, ap_hz, phys_hz = ticks.first, ticks.max_ticks, ticks.last_us, ticks.ap_hz, ticks.phys_hz
    until_s = min(ticks.until_s, window.until_s)
    done_steps, z, v, a = start.done_steps, start.z_m, start.v_mps, start.a_mps2
    sensor, held, noise, noise_first = sensors.row, sensors.held, sensors.noise, sensors.noise_first
    state, settings, table, design, power = window.state, window.settings, window.table, window.design, window.power
    psc = window.psc  # it or table None: this kernel compiles for one depth controller, as fast_tick does
    tasks_due, task_periods = window.tasks_due, window.task_periods
    dt = 1.0 / phys_hz
    ran = kept = 0
    room = checkpoints.shape[0]
    ideal = sensor[SENSOR.ideal] == 1.0
    noise_end = noise_first + noise.shape[0]
    trial = plant_state.copy()  # the plant's state at the tick being tried, kept only if fast_tick runs it
    while ran < max_ticks:
        tick = first + ran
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
            z_tick, v_tick, a_tick = integrate(done_steps * dt, z, v, state[SPAN.thrust_n], dt, steps, plant, trial)
        held_slot, held_pa, held_s = held[HELD.slot], held[HELD.pressure_pa], held[HELD.time_s]
        if ideal:
            pressure = _pressure_at(z_tick, sensor[SENSOR.atmosphere_pa], sensor[SENSOR.rho_g])
            accel, sampled_s = 0.0, t
        else:
            draws = tick - noise_first
            slot = _pressure_slot(now_us)
            if slot >= 0 and slot != held_slot:
                held_slot, held_s = slot, t
                held_pa = _bar30_pressure(_pressure_at(z_tick, sensor[SENSOR.atmosphere_pa], sensor[SENSOR.rho_g]),
                                          sensor[SENSOR.pressure_noise_pa] * noise[draws, NOISE.pressure],
                                          sensor[SENSOR.pressure_step_pa])
            pressure, sampled_s = held_pa, held_s
            accel = _imu_accel(a_tick, sensor[SENSOR.accel_bias_mps2], sensor[SENSOR.accel_noise_mps2],
                               noise[draws, NOISE.accel])
        row = checkpoints[min(kept, room - 1)]
        if not fast_tick(t, pressure, v_tick, accel, sampled_s, state, settings, table, design, power, psc, row, due):
            break
        z, v, a, done_steps = z_tick, v_tick, a_tick, done_steps + steps
        held[HELD.slot], held[HELD.pressure_pa], held[HELD.time_s] = held_slot, held_pa, held_s
        for j in range(trial.size):
            plant_state[j] = trial[j]
        if due:
            m, h, p = CHECKPOINT.motion, CHECKPOINT.held, CHECKPOINT.plant_state
            row[m + MOTION.done_steps], row[m + MOTION.z_m], row[m + MOTION.v_mps] = done_steps, z, v
            row[m + MOTION.a_mps2], row[CHECKPOINT.tick] = a, tick
            row[h + HELD.slot], row[h + HELD.pressure_pa], row[h + HELD.time_s] = held_slot, held_pa, held_s
            for j in range(plant_state.size):
                row[p + j] = plant_state[j]
            for i in range(tasks_due.size):
                if t >= tasks_due[i]:
                    tasks_due[i] = _due_after_s(t, task_periods[i])
            kept += 1
        ran += 1
    return ran, (done_steps, z, v, a), kept


def fly_window(window: QuietWindow, ticks: Ticks, start: Motion, plant: np.ndarray, plant_state: np.ndarray,
               sensor: DepthSensor, checkpoints: np.ndarray) -> tuple[int, Motion, int]:
    """fly_quiet on an Autopilot.quiet_window, reading sensor (its noise block holding tick ticks.first; its held
    sample left as after the last tick run): (ticks run, the plant's motion after them, checkpoints kept);
    window.state holds the firmware's state after the ticks run."""
    noise_first, noise = sensor.block(ticks.first)
    held = HELD.pack(sensor.held)
    sensing = Sensing(row=sensor.row, held=held, noise_first=noise_first, noise=noise)
    ran, motion, kept = fly_quiet(tuple(ticks), plant, plant_state, tuple(start), tuple(sensing), tuple(window),
                                  checkpoints)
    sensor.held = HELD.unpack(held)
    return ran, Motion._make(motion), kept


def span_rows(checkpoints: np.ndarray, kept: int) -> np.ndarray:
    """The firmware's rows (SPAN) of the first kept checkpoints: what Autopilot.absorb_span runs the tasks on."""
    return checkpoints[:kept, CHECKPOINT.span:CHECKPOINT.span + SPAN.size]
