"""ArduSub's depth controller: AC_PosControl's vertical axis and the motors' throttle, as pure float kernels.

Written from ArduPilot's source (ArduSub 4.7.0-dev, the build the SITL's comparisons fly) to stand beside the SMC:
the kinematic input shaping of a new target (AP_Math/control.cpp: sqrt_controller, shape_accel,
shape_vel_accel, shape_pos_vel_accel, update_pos_vel_accel), the position P with its error limits (AC_P_1D),
the velocity PID (AC_PID_Basic), the acceleration PID with its target, error and derivative filters (AC_PID),
the throttle around the hover throttle (update_U_controller), and the motors' throttle filter, bidirectional
mixing and PWM (AP_MotorsMulticopter, AP_Motors6DOF, vectored frame). The hot functions take plain floats and
two float rows: the parameters (PSC, PscParams.row) and the controller's state (STATE), updated in
place, so firmware_sim.jit compiles them and a loop over vehicles can hold one row each.

Frame and units: the state is in ArduPilot's vertical frame, up positive (U), in SI (m, m/s, m/s^2); the
step functions take uvsitl's depth (down positive) and convert. The acceleration PID keeps ArduPilot's units,
cm/s^2 in and per-mille throttle out (its P of 0.5 turns 1 cm/s^2 of error into 0.05 % throttle), so its
gains and IMAX are the PSC_ACCZ_* numbers as a ground station shows them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from firmware_sim.jit import kernel
from firmware_sim.layout import layout

LOOP_HZ = 400.0              # SCHED_LOOP_RATE: ArduSub's fast loop, where the depth controller runs
FLT_EPSILON = 1.1920929e-07  # ArduPilot's is_zero / is_positive / is_negative threshold (float's epsilon)
GRAVITY_MSS = 9.80665        # m/s^2, AP_Math's GRAVITY_MSS
RELAX_TC_S = 0.16            # s, POSCONTROL_RELAX_TC: the I term decays to 5 % in half a second
OVERSPEED_GAIN = 2.0         # POSCONTROL_OVERSPEED_GAIN_U
ACCEL_CAP_MSS = 7.5          # m/s^2, the 750 cm/s^2 cap on the shaping's deceleration (input_*_U_cm)
STOP_UP_MAX_M, STOP_DOWN_MAX_M = 3.0, 2.0  # POSCONTROL_STOPPING_DIST_UP_MAX / _DOWN_MAX: a stopping point's reach
MANUAL_THROTTLE_IN = 0.0     # the attitude controller's throttle after MANUAL, which drives the motors around it
PWM_NEUTRAL_US, PWM_RANGE_US = 1500.0, 400.0  # AP_Motors6DOF::calc_thrust_to_pwm at MOT_PWM_MIN/MAX 1100/1900


class PidGains(NamedTuple):
    """One PID's gains as the kernels read them (a PID sub-row of PSC): PscParams' velz_* or accz_* of these names."""

    p: float
    i: float
    d: float
    ff: float
    imax: float
    fltt_hz: float   # the target's filter
    flte_hz: float   # the error's
    fltd_hz: float   # the derivative's


class PscRow(NamedTuple):
    """PscParams as the float row the kernels read (PSC, made by PscParams.row)."""

    posz_p: float
    jerk_z: float
    thst_hover: float
    throttle_cutoff_hz: float
    velz: PidGains
    accz: PidGains


class PidState(NamedTuple):
    """One PID's memory (a PID_STATE sub-row of STATE): its filtered target and error, the error's derivative, the
    integrator, and reset (1.0: pending, the filters take the next input raw)."""

    target: float
    error: float
    derivative: float
    integrator: float
    reset: float


class PscState(NamedTuple):
    """The controller's state row (STATE), ArduPilot's frame (up positive, SI): the shaped desired path, the
    targets the PIDs track, the position error and its bounds, the shaping's limits, the throttle, the motors'
    limit flags (1.0: at that limit; limit_z +1 upper, -1 lower), the goal being shaped towards and each PID's
    memory."""

    pos_desired: float
    vel_desired: float
    accel_desired: float
    pos_target: float
    vel_target: float
    accel_target: float
    pos_error: float
    err_min: float
    err_max: float
    d1_max: float
    vel_max_down: float
    vel_max_up: float
    accel_max: float
    jerk_max: float
    accz_imax: float
    throttle_in: float
    throttle_filt: float
    limit_lower: float
    limit_upper: float
    limit_z: float
    goal_pos: float
    goal_vel: float
    goal_accel: float
    velz: PidState
    accz: PidState


PID, PSC = layout(PidGains), layout(PscRow)
PID_STATE, STATE = layout(PidState), layout(PscState)


@dataclass(frozen=True)
class PscParams:
    """ArduSub's PSC_* depth parameters at the firmware's defaults (the real ArduSub 4.7.0-dev reports these).

    posz_p 1/s; velz_*: P 1/s, I 1/s^2, D -, FF -, IMAX m/s^2 (PSC_VELZ_IMAX 1000 cm/s^2), filters Hz;
    accz_*: P, I, D, FF in per-mille throttle per cm/s^2 (and per s), IMAX per-mille (it is raised to the hover
    throttle's 500 in flight), filters Hz; jerk_z m/s^3 (PSC_JERK_Z); thst_hover the hover throttle (MOT_THST_HOVER,
    0..1, never learned by ArduSub); throttle_cutoff_hz the motors' throttle filter the position controller asks
    for (POSCONTROL_THROTTLE_CUTOFF_FREQ_HZ).
    """

    posz_p: float = 3.0
    jerk_z: float = 50.0
    thst_hover: float = 0.5
    throttle_cutoff_hz: float = 2.0
    velz_p: float = 8.0
    velz_i: float = 0.0
    velz_d: float = 0.0
    velz_ff: float = 0.0
    velz_imax: float = 10.0
    velz_fltt_hz: float = 0.0
    velz_flte_hz: float = 5.0
    velz_fltd_hz: float = 5.0
    accz_p: float = 0.5
    accz_i: float = 0.1
    accz_d: float = 0.0
    accz_ff: float = 0.0
    accz_imax: float = 100.0
    accz_fltt_hz: float = 0.0
    accz_flte_hz: float = 20.0
    accz_fltd_hz: float = 0.0

    def row(self) -> np.ndarray:
        """The parameters as the float row the kernels read (PSC)."""
        return PSC.pack(self, velz=self._gains("velz"), accz=self._gains("accz"))

    def _gains(self, pid: str) -> PidGains:
        """The gains of the PID named pid (velz, accz): the fields of that prefix."""
        return PidGains(*(getattr(self, f"{pid}_{name}") for name in PidGains._fields))


@dataclass(frozen=True)
class SpeedLimits:
    """The shaping's and the correction's limits a mode sets: down_mps, up_mps (m/s, both > 0), accel_mss (m/s^2).

    ALT_HOLD uses the pilot's (PILOT_SPEED_DN 0 means PILOT_SPEED_UP, PILOT_ACCEL_Z), GUIDED's position-velocity
    targets the waypoint navigator's (WPNAV_SPEED_DN, WPNAV_SPEED_UP, WPNAV_ACCEL_Z), at ArduSub's defaults.
    """

    down_mps: float
    up_mps: float
    accel_mss: float


ALT_HOLD_LIMITS = SpeedLimits(1.0, 1.0, 1.0)  # PILOT_SPEED_DN 0 -> PILOT_SPEED_UP 100 cm/s, PILOT_ACCEL_Z 100 cm/s^2
GUIDED_LIMITS = SpeedLimits(1.5, 2.5, 1.0)    # WPNAV_SPEED_DN 150, WPNAV_SPEED_UP 250 cm/s, WPNAV_ACCEL_Z 100 cm/s^2


def new_state(params: np.ndarray) -> np.ndarray:
    """A controller state row (STATE) at rest, neutral throttle, both PIDs waiting to reset their filters."""
    x = np.zeros(STATE.size)
    x[STATE.throttle_in] = x[STATE.throttle_filt] = 0.5
    x[STATE.accz_imax] = params[PSC.accz + PID.imax]
    x[STATE.velz + PID_STATE.reset] = x[STATE.accz + PID_STATE.reset] = 1.0
    return x


@kernel
def lowpass_alpha(dt: float, cutoff_hz: float) -> float:
    """calc_lowpass_alpha_dt: the first-order low-pass's gain per step of dt (s) at cutoff_hz; 1 (no filter) for
    a cutoff or step that is not positive."""
    if dt <= 0.0 or cutoff_hz <= 0.0:
        return 1.0
    return dt / (dt + 1.0 / (2.0 * math.pi * cutoff_hz))


@kernel
def clamp(x: float, low: float, high: float) -> float:
    """constrain_float: x within [low, high]."""
    return low if x < low else high if x > high else x


@kernel
def sqrt_controller(error: float, p: float, second_ord_lim: float, dt: float) -> float:
    """The correction rate for error: p error near zero, sqrt(2 lim (|error| - lim / 2p^2)) beyond lim / p^2, so
    the rate's own rate stays within second_ord_lim; clipped so one step of dt (s) does not pass zero."""
    if second_ord_lim < FLT_EPSILON:
        rate = error * p
    elif abs(p) < FLT_EPSILON:
        rate = math.copysign(math.sqrt(2.0 * second_ord_lim * abs(error)), error) if error != 0.0 else 0.0
    else:
        linear_dist = second_ord_lim / (p * p)
        if error > linear_dist:
            rate = math.sqrt(2.0 * second_ord_lim * (error - 0.5 * linear_dist))
        elif error < -linear_dist:
            rate = -math.sqrt(2.0 * second_ord_lim * (-error - 0.5 * linear_dist))
        else:
            rate = error * p
    if dt >= FLT_EPSILON:
        return clamp(rate, -abs(error) / dt, abs(error) / dt)
    return rate


@kernel
def inv_sqrt_controller(output: float, p: float, d_max: float) -> float:
    """The error at which sqrt_controller gives output (the stopping distance of a rate, stopping_distance)."""
    if d_max >= FLT_EPSILON and abs(p) < FLT_EPSILON:
        return output * output / (2.0 * d_max)
    if d_max < FLT_EPSILON:
        return output / p if abs(p) >= FLT_EPSILON else 0.0
    if abs(output) < d_max / p:
        return output / p
    stopping = 0.5 * d_max / (p * p) + output * output / (2.0 * d_max)
    return stopping if output > 0.0 else -stopping


@kernel
def shape_accel(accel_desired: float, accel: float, jerk_max: float, dt: float) -> float:
    """accel moved towards accel_desired by at most jerk_max dt (m/s^2)."""
    if jerk_max < FLT_EPSILON or dt <= 0.0:
        return accel
    return accel + clamp(accel_desired - accel, -jerk_max * dt, jerk_max * dt)


@kernel
def shape_vel_accel(vel_desired: float, accel_desired: float, vel: float, accel: float, accel_min: float,
                    accel_max: float, jerk_max: float, dt: float, limit_total: bool) -> float:
    """The next acceleration of a jerk-limited path from (vel, accel) to vel_desired plus accel_desired: a sqrt
    controller on the velocity error whose gain jerk/accel reaches the bound in the error's direction, the
    correction within [accel_min, accel_max] (the total too when limit_total), then shape_accel."""
    if accel_min > -FLT_EPSILON or accel_max < FLT_EPSILON or jerk_max < FLT_EPSILON:
        return accel
    vel_error = vel_desired - vel
    kpa = jerk_max / accel_max if vel_error >= FLT_EPSILON else jerk_max / -accel_min
    target = clamp(sqrt_controller(vel_error, kpa, jerk_max, dt), accel_min, accel_max) + accel_desired
    if limit_total:
        target = clamp(target, accel_min, accel_max)
    return shape_accel(target, accel, jerk_max, dt)


@kernel
def shape_pos_vel_accel(pos_desired: float, vel_desired: float, accel_desired: float, pos: float, vel: float,
                        accel: float, vel_min: float, vel_max: float, accel_min: float, accel_max: float,
                        jerk_max: float, dt: float, limit_total: bool) -> float:
    """The next acceleration of a path from (pos, vel, accel) to pos_desired: the velocity that closes the error
    with half the braking acceleration and jerk (sqrt controller, gain jerk / 2 accel), within [vel_min,
    vel_max], plus vel_desired, then shape_vel_accel."""
    if vel_min >= FLT_EPSILON or vel_max <= -FLT_EPSILON or accel_min > -FLT_EPSILON or accel_max < FLT_EPSILON \
            or jerk_max < FLT_EPSILON:
        return accel
    pos_error = pos_desired - pos
    if pos_error >= FLT_EPSILON:
        accel_tc, kpv = -0.5 * accel_min, 0.5 * jerk_max / -accel_min
    else:
        accel_tc, kpv = 0.5 * accel_max, 0.5 * jerk_max / accel_max
    vel_target = sqrt_controller(pos_error, kpv, accel_tc, dt)
    if vel_min <= -FLT_EPSILON or vel_max >= FLT_EPSILON:
        vel_target = clamp(vel_target, vel_min, vel_max)
    vel_target += vel_desired
    if limit_total and vel_max > vel_min:
        vel_target = clamp(vel_target, vel_min, vel_max)
    return shape_vel_accel(vel_target, accel_desired, vel, accel, accel_min, accel_max, jerk_max, dt, limit_total)


@kernel
def update_vel_accel(vel: float, accel: float, dt: float, limit: float, vel_error: float) -> float:
    """vel after dt under accel, except that a step in the direction of limit (+1 up, -1 down, 0 none) that would
    grow a velocity error in that direction is dropped, or cut to bring vel to zero when vel opposes it."""
    delta = accel * dt
    if delta * limit >= FLT_EPSILON and vel_error * limit >= FLT_EPSILON:
        delta = clamp(delta, -abs(vel), abs(vel)) if vel * limit <= -FLT_EPSILON else 0.0
    return vel + delta


@kernel
def update_pos_vel_accel(pos: float, vel: float, accel: float, dt: float, limit: float, pos_error: float,
                         vel_error: float) -> tuple[float, float]:
    """(pos, vel) after dt under accel, the position step dropped when it would grow pos_error in the direction
    of limit, the velocity as update_vel_accel."""
    delta = vel * dt + 0.5 * accel * dt * dt
    if delta * limit >= FLT_EPSILON and pos_error * limit >= FLT_EPSILON:
        delta = 0.0
    return pos + delta, update_vel_accel(vel, accel, dt, limit, vel_error)


@kernel
def pid_filter(target: float, measurement: float, dt: float, q: np.ndarray, g: int, x: np.ndarray, s: int) -> None:
    """The filters of a PID whose gains start at q[g] (PID) and memory at x[s] (PID_STATE): the
    target low-passed at FLTT, the error at FLTE and its derivative at FLTD; on a reset, the raw target and error
    and a zero derivative."""
    if x[s + PID_STATE.reset] == 1.0:
        x[s + PID_STATE.reset] = 0.0
        x[s + PID_STATE.target] = target
        x[s + PID_STATE.error] = target - measurement
        x[s + PID_STATE.derivative] = 0.0
        return
    target_at, error_at, derivative_at = s + PID_STATE.target, s + PID_STATE.error, s + PID_STATE.derivative
    x[target_at] += lowpass_alpha(dt, q[g + PID.fltt_hz]) * (target - x[target_at])
    last = x[error_at]
    x[error_at] += lowpass_alpha(dt, q[g + PID.flte_hz]) * ((x[target_at] - measurement) - last)
    if dt > 0.0:
        x[derivative_at] += lowpass_alpha(dt, q[g + PID.fltd_hz]) * ((x[error_at] - last) / dt - x[derivative_at])


@kernel
def pid_basic_update(target: float, measurement: float, dt: float, limit_neg: bool, limit_pos: bool,
                     q: np.ndarray, g: int, x: np.ndarray, s: int) -> float:
    """AC_PID_Basic::update_all: P + I + D + FF target. The integrator does not grow with an error towards a
    limited side (limit_neg, limit_pos), stays within IMAX, and is zero with no I gain."""
    pid_filter(target, measurement, dt, q, g, x, s)
    error, integrator_at = x[s + PID_STATE.error], s + PID_STATE.integrator
    if q[g + PID.i] == 0.0:
        x[integrator_at] = 0.0
    elif not ((limit_neg and error <= -FLT_EPSILON) or (limit_pos and error >= FLT_EPSILON)):
        x[integrator_at] = clamp(x[integrator_at] + error * q[g + PID.i] * dt, -q[g + PID.imax], q[g + PID.imax])
    return (error * q[g + PID.p] + x[integrator_at] + x[s + PID_STATE.derivative] * q[g + PID.d]
            + target * q[g + PID.ff])


@kernel
def pid_update(target: float, measurement: float, dt: float, limit: bool, imax: float, q: np.ndarray, g: int,
               x: np.ndarray, s: int) -> float:
    """AC_PID::update_all: P + I + D on the filtered target and error (the feed-forward is the caller's). Limited,
    the integrator may only shrink; it stays within imax and is zero with no I gain."""
    pid_filter(target, measurement, dt, q, g, x, s)
    error, integrator = x[s + PID_STATE.error], x[s + PID_STATE.integrator]
    if q[g + PID.i] == 0.0 or dt <= 0.0:
        x[s + PID_STATE.integrator] = 0.0
    elif not limit or (integrator >= FLT_EPSILON and error <= -FLT_EPSILON) or \
            (integrator <= -FLT_EPSILON and error >= FLT_EPSILON):
        x[s + PID_STATE.integrator] = clamp(integrator + error * q[g + PID.i] * dt, -imax, imax)
    return error * q[g + PID.p] + x[s + PID_STATE.integrator] + x[s + PID_STATE.derivative] * q[g + PID.d]


@kernel
def set_limits(speed_down: float, speed_up: float, accel: float, q: np.ndarray, x: np.ndarray) -> None:
    """set_max_speed_accel_U_cm and set_correction_speed_accel_U_cm with the same limits (m/s, m/s^2; the modes
    do): the shaping's speeds and acceleration, its jerk (PSC_JERK_Z, no more than the acceleration PID's
    target and error filters pass: min(g, accel) 2 pi f / 5), and the position P's error bounds, the errors
    whose sqrt correction is the speed limits with the acceleration as its second-order limit."""
    if speed_down >= FLT_EPSILON:
        x[STATE.vel_max_down] = -speed_down
    if speed_up >= FLT_EPSILON:
        x[STATE.vel_max_up] = speed_up
    if accel >= FLT_EPSILON:
        x[STATE.accel_max] = accel
    jerk, reach = q[PSC.jerk_z], min(GRAVITY_MSS, x[STATE.accel_max]) * 2.0 * math.pi / 5.0
    if q[PSC.accz + PID.fltt_hz] >= FLT_EPSILON:
        jerk = min(jerk, reach * q[PSC.accz + PID.fltt_hz])
    if q[PSC.accz + PID.flte_hz] >= FLT_EPSILON:
        jerk = min(jerk, reach * q[PSC.accz + PID.flte_hz])
    x[STATE.jerk_max] = jerk
    kp = q[PSC.posz_p]
    x[STATE.d1_max] = accel if accel >= FLT_EPSILON else 0.0
    d1_max = x[STATE.d1_max]
    x[STATE.err_min] = inv_sqrt_controller(-speed_down, kp, d1_max) if kp >= FLT_EPSILON and speed_down > 0.0 else 0.0
    x[STATE.err_max] = inv_sqrt_controller(speed_up, kp, d1_max) if kp >= FLT_EPSILON and speed_up > 0.0 else 0.0


@kernel
def init_controller(pos: float, vel: float, accel: float, q: np.ndarray, x: np.ndarray) -> None:
    """init_U_controller at the measured height pos (m, up), climb rate vel (m/s) and acceleration accel (m/s^2,
    up): targets there, the velocity PID reset and emptied, the acceleration target the measured one (within the
    limit), and the acceleration PID's integrator set to give the present throttle."""
    x[STATE.pos_target] = x[STATE.pos_desired] = pos
    x[STATE.vel_target] = x[STATE.vel_desired] = vel
    x[STATE.velz + PID_STATE.reset], x[STATE.velz + PID_STATE.integrator] = 1.0, 0.0
    x[STATE.accel_target] = x[STATE.accel_desired] = clamp(accel, -x[STATE.accel_max], x[STATE.accel_max])
    x[STATE.accz + PID_STATE.reset] = 1.0
    accel_target, hover = x[STATE.accel_target], q[PSC.thst_hover]
    wanted = (x[STATE.throttle_in] - hover) * 1000.0 - q[PSC.accz + PID.p] * 100.0 * (accel_target - accel) \
        - q[PSC.accz + PID.ff] * 100.0 * accel_target
    x[STATE.accz + PID_STATE.integrator] = clamp(wanted, -x[STATE.accz_imax], x[STATE.accz_imax])


@kernel
def relax_controller(pos: float, vel: float, accel: float, throttle: float, dt: float, q: np.ndarray,
                     x: np.ndarray) -> None:
    """relax_U_controller: init_controller, then the acceleration integrator moved towards the one that gives
    throttle by dt / (dt + 0.16 s), as the modes do while disarmed."""
    init_controller(pos, vel, accel, q, x)
    wanted = clamp((throttle - q[PSC.thst_hover]) * 1000.0, -x[STATE.accz_imax], x[STATE.accz_imax])
    if dt > 0.0:
        integrator_at = STATE.accz + PID_STATE.integrator
        x[integrator_at] += (wanted - x[integrator_at]) * dt / (dt + RELAX_TC_S)


@kernel
def overspeed_gain(x: np.ndarray) -> float:
    """calculate_overspeed_gain: 2 v / v_max when the desired velocity is past a speed limit, else 1."""
    v, down, up = x[STATE.vel_desired], x[STATE.vel_max_down], x[STATE.vel_max_up]
    if v < down and down != 0.0:
        return OVERSPEED_GAIN * v / down
    if v > up and up != 0.0:
        return OVERSPEED_GAIN * v / up
    return 1.0


@kernel
def advance_desired(dt: float, x: np.ndarray) -> None:
    """The desired path moved on by dt, not further into a limited direction (update_pos_vel_accel with the
    limit vector and the position and velocity errors)."""
    x[STATE.pos_desired], x[STATE.vel_desired] = update_pos_vel_accel(
        x[STATE.pos_desired], x[STATE.vel_desired], x[STATE.accel_desired], dt, x[STATE.limit_z], x[STATE.pos_error],
        x[STATE.velz + PID_STATE.error])


@kernel
def input_pos_vel_accel(dt: float, x: np.ndarray) -> None:
    """input_pos_vel_accel_U_cm for the goal (STATE's goal_pos m up, goal_vel, goal_accel): the desired path
    advanced, its acceleration shaped towards the goal within the speed, acceleration and jerk limits (the totals
    too), then the goal itself advanced by dt."""
    gain = overspeed_gain(x)
    accel_max, jerk = x[STATE.accel_max] * gain, x[STATE.jerk_max] * gain
    advance_desired(dt, x)
    x[STATE.accel_desired] = shape_pos_vel_accel(
        x[STATE.goal_pos], x[STATE.goal_vel], x[STATE.goal_accel], x[STATE.pos_desired], x[STATE.vel_desired],
        x[STATE.accel_desired], x[STATE.vel_max_down], x[STATE.vel_max_up], -clamp(accel_max, 0.0, ACCEL_CAP_MSS),
        accel_max, jerk, dt, True)
    x[STATE.goal_pos], x[STATE.goal_vel] = update_pos_vel_accel(x[STATE.goal_pos], x[STATE.goal_vel],
                                                                x[STATE.goal_accel], dt, 0.0, 0.0, 0.0)


@kernel
def input_climb_rate(climb_mps: float, dt: float, x: np.ndarray) -> None:
    """set_pos_target_U_from_climb_rate_cm (input_vel_accel_U_cm with no acceleration): the desired path advanced
    and its acceleration shaped towards the climb rate climb_mps (m/s, up) within the limits."""
    gain = overspeed_gain(x)
    accel_max, jerk = x[STATE.accel_max] * gain, x[STATE.jerk_max] * gain
    advance_desired(dt, x)
    x[STATE.accel_desired] = shape_vel_accel(climb_mps, 0.0, x[STATE.vel_desired], x[STATE.accel_desired],
                                       -clamp(accel_max, 0.0, ACCEL_CAP_MSS), accel_max, jerk, dt, True)


@kernel
def update_controller(pos: float, vel: float, accel: float, dt: float, q: np.ndarray, x: np.ndarray) -> float:
    """update_U_controller at the measured height pos (m, up), climb rate vel (m/s) and acceleration accel (m/s^2,
    up): the position P (sqrt, its error bounded, dragging the target), plus the desired velocity; the velocity
    PID, plus the desired acceleration; the acceleration PID in cm/s^2 to per-mille throttle around the hover
    throttle (its IMAX raised to the hover's). Returns the throttle (0..1) handed to the motors (STATE.throttle_in)."""
    x[STATE.pos_target] = x[STATE.pos_desired]
    error = x[STATE.pos_target] - pos
    if x[STATE.err_min] <= -FLT_EPSILON and error < x[STATE.err_min]:
        error = x[STATE.err_min]
        x[STATE.pos_target] = pos + error
    elif x[STATE.err_max] >= FLT_EPSILON and error > x[STATE.err_max]:
        error = x[STATE.err_max]
        x[STATE.pos_target] = pos + error
    x[STATE.pos_error] = error
    x[STATE.pos_desired] = x[STATE.pos_target]
    x[STATE.vel_target] = sqrt_controller(error, q[PSC.posz_p], x[STATE.d1_max], dt) + x[STATE.vel_desired]
    lower, upper = x[STATE.limit_lower] == 1.0, x[STATE.limit_upper] == 1.0
    x[STATE.accel_target] = pid_basic_update(x[STATE.vel_target], vel, dt, lower, upper, q, PSC.velz, x, STATE.velz) \
        + x[STATE.accel_desired]
    hover = q[PSC.thst_hover]
    x[STATE.accz_imax] = max(x[STATE.accz_imax], hover * 1000.0)
    out = pid_update(100.0 * x[STATE.accel_target], 100.0 * accel, dt, lower or upper, x[STATE.accz_imax], q, PSC.accz,
                     x, STATE.accz)
    throttle = 0.001 * (out + q[PSC.accz + PID.ff] * x[STATE.accz + PID_STATE.target]) + hover
    x[STATE.throttle_in] = throttle
    x[STATE.limit_z] = 1.0 if upper else -1.0 if lower else 0.0
    return throttle


@kernel
def motors_output(dt: float, q: np.ndarray, x: np.ndarray) -> float:
    """The motors' output at the start of a fast loop: the last throttle handed over, low-passed at the cutoff the
    position controller asked for and kept in 0..1, as the bidirectional throttle 2 (throttle - 0.5) in [-1, 1]
    (+ up); at either end the limit flags the next update reads are set."""
    last = x[STATE.throttle_filt]
    filt = last + lowpass_alpha(dt, q[PSC.throttle_cutoff_hz]) * (x[STATE.throttle_in] - last)
    filt = clamp(filt, 0.0, 1.0)
    x[STATE.throttle_filt] = filt
    b = clamp(2.0 * (filt - 0.5), -1.0, 1.0)
    x[STATE.limit_lower] = 1.0 if b <= -1.0 else 0.0
    x[STATE.limit_upper] = 1.0 if b >= 1.0 else 0.0
    return b


@kernel
def vertical_pwm_us(b: float) -> float:
    """The PWM (us) of a vertical thruster of the vectored frames for the bidirectional throttle b (+ up): its
    throttle factor is -1 (AP_Motors6DOF), so 1500 - 400 b, above 1500 pushing down."""
    return PWM_NEUTRAL_US - PWM_RANGE_US * clamp(b, -1.0, 1.0)


@kernel
def thrust_command_n(b: float, max_n: float, min_n: float) -> float:
    """The vertical force (N, + down) the thrusters give for b with a thrust linear in the PWM's offset: -b of the
    most they push down (max_n) or up (-min_n, min_n < 0). It is also the command uvsitl's propulsion turns back
    into vertical_pwm_us(b) with no motor dead band, so through the T200 model it is ArduSub's PWM exactly."""
    share = -clamp(b, -1.0, 1.0)
    return share * max_n if share >= 0.0 else -share * min_n


@kernel
def guided_step(z: float, v: float, a: float, dt: float, max_n: float, min_n: float, q: np.ndarray,
                x: np.ndarray) -> float:
    """One 400 Hz fast loop in GUIDED towards the goal in x (goal_* m up, set by set_depth_goal) from the measured
    depth z (m), its rate v (m/s) and acceleration a (m/s^2), all down positive. In ArduSub's order: the motors
    output the throttle of the last loop (the force over this step, returned, N + down), then the goal is shaped
    into the desired path and the controller sets the next throttle."""
    u = thrust_command_n(motors_output(dt, q, x), max_n, min_n)
    input_pos_vel_accel(dt, x)
    update_controller(-z, -v, -a, dt, q, x)
    return u


@kernel
def althold_step(climb_mps: float, z: float, v: float, a: float, dt: float, max_n: float, min_n: float,
                 q: np.ndarray, x: np.ndarray) -> float:
    """One fast loop in ALT_HOLD with the pilot's climb rate climb_mps (m/s, up; 0 holds), as guided_step."""
    u = thrust_command_n(motors_output(dt, q, x), max_n, min_n)
    input_climb_rate(climb_mps, dt, x)
    update_controller(-z, -v, -a, dt, q, x)
    return u


def engage(limits: SpeedLimits, z: float, v: float, a: float, q: np.ndarray, x: np.ndarray) -> None:
    """A mode taking over at depth z (m), rate v (m/s) and acceleration a (m/s^2, down positive): its limits set
    and the controller initialised there (ModeAlthold::init, guided_posvelaccel_control_start)."""
    set_limits(limits.down_mps, limits.up_mps, limits.accel_mss, q, x)
    init_controller(-z, -v, -a, q, x)


def stopping_point(z: float, v: float, q: np.ndarray, x: np.ndarray) -> float:
    """get_stopping_point_U_cm of a controller not yet running, at depth z (m) and rate v (m/s), down positive:
    the height (m, up) where braking at the limits' acceleration (set_limits) would stop it, within the reach."""
    reach = inv_sqrt_controller(-v, q[PSC.posz_p], x[STATE.accel_max])
    return -z + clamp(reach, -STOP_DOWN_MAX_M, STOP_UP_MAX_M)


@kernel
def wpnav_hold_step(stop: float, z: float, v: float, a: float, dt: float, max_n: float, min_n: float,
                    q: np.ndarray, x: np.ndarray) -> float:
    """One fast loop in GUIDED before a goal: AC_WPNav holding the stopping point stop (m, up) it was given on
    entry (guided_pos_control_start), the desired path set there at rest (set_pos_vel_accel, no shaping); else as
    guided_step."""
    u = thrust_command_n(motors_output(dt, q, x), max_n, min_n)
    x[STATE.pos_desired], x[STATE.vel_desired], x[STATE.accel_desired] = stop, 0.0, 0.0
    update_controller(-z, -v, -a, dt, q, x)
    return u


def set_depth_goal(depth_m: float, x: np.ndarray) -> None:
    """A GUIDED position target at depth_m (m, down) with no velocity or acceleration (guided_set_posvelaccel)."""
    x[STATE.goal_pos], x[STATE.goal_vel], x[STATE.goal_accel] = -depth_m, 0.0, 0.0
