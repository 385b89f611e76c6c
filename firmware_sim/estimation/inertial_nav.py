"""Depth and vertical velocity from the accelerometer and the pressure sensor: a third-order complementary
filter, as ArduPilot's AP_InertialNav (libraries/AP_InertialNav, the filter ArduCopter flew before the EKF).

The accelerometer (less its estimated bias) is integrated at every tick into velocity and depth; each new
pressure sample's depth error e corrects depth, velocity and the accelerometer's bias at the gains
k1 = 3/TC, k2 = 3/TC^2, k3 = 1/TC^3. In continuous time the estimate is then

    Z = [(k1 s^2 + k2 s + k3) Z_baro + s A_imu] / (s + 1/TC)^3,

complementary (a true depth seen by both sensors passes exactly), with a triple pole at -1/TC: the pressure
sensor's noise is low-passed at third order, the accelerometer's bias is estimated (its depth error dies out),
and the estimate does not lag a ramp or step the accelerometer also sees. A complementary filter rather than a
steady-state Kalman filter: the same structure with one tuning number, TC, whose response has the closed form
above (tests/firmware/estimation/test_inertial_nav.py checks it), and the filter an ArduSub vehicle's depth
estimate descends from.
"""

from __future__ import annotations

from typing import NamedTuple

from firmware_sim.jit import kernel
from firmware_sim.layout import layout

MAX_FUSE_GAP_S = 0.1  # s: a sample after a longer gap (the sensor back from a dropout) corrects as one after this


class InertialGains(NamedTuple):
    """The correction gains of time constant TC (s): depth k1 = 3/TC (1/s), velocity k2 = 3/TC^2 (1/s^2),
    accelerometer bias k3 = 1/TC^3 (1/s^3), the coefficients of (s + 1/TC)^3."""

    k1: float
    k2: float
    k3: float


GAINS = layout(InertialGains)


def inertial_gains(tc_s: float) -> InertialGains:
    """The gains whose three poles all sit at -1/tc_s (rad/s)."""
    return InertialGains(3.0 / tc_s, 3.0 / tc_s ** 2, 1.0 / tc_s ** 3)


def inertial_update(depth_m: float, velocity_mps: float, accel_mps2: float, correction_mps2: float, last_s: float,
                    sample_s: float, time_s: float, imu_mps2: float, measured_m: float, pressure_time_s: float,
                    k1: float, k2: float, k3: float) -> tuple[float, float, float, float, float, float]:
    """The estimate (depth m, velocity m/s, acceleration m/s^2, bias correction m/s^2, last tick's time s, last
    fused sample's time s) after a tick at time_s (the last at last_s) reading imu_mps2 (vertical, + down) and
    a pressure sample of depth measured_m taken at pressure_time_s (fused only when newer than sample_s).

    The corrected acceleration imu_mps2 + correction_mps2 moves depth and velocity over the tick (constant over
    it); a new sample's error then corrects them, each gain times the time since the last fused sample (at most
    MAX_FUSE_GAP_S). A tick not after the last is ignored.
    Plain floats: the per-tick path runs it as Python, firmware_sim.flight.fast_tick compiled (jit.kernel of it).
    """
    dt = time_s - last_s
    if dt <= 0.0:
        return depth_m, velocity_mps, accel_mps2, correction_mps2, last_s, sample_s
    accel = imu_mps2 + correction_mps2
    depth_m += (velocity_mps + 0.5 * accel * dt) * dt
    velocity_mps += accel * dt
    if pressure_time_s > sample_s:
        gap = min(pressure_time_s - sample_s, MAX_FUSE_GAP_S)
        error = measured_m - depth_m
        depth_m += k1 * error * gap
        velocity_mps += k2 * error * gap
        correction_mps2 += k3 * error * gap
        sample_s = pressure_time_s
    return depth_m, velocity_mps, accel, correction_mps2, time_s, sample_s


# inertial_update for the compiled callers (firmware_sim.flight.fast_tick, .estimation.ardusub_depth): one to compile
compiled_inertial_update = kernel(inertial_update)
