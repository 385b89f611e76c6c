"""Depth and vertical velocity from the external pressure sensor: hydrostatics plus an alpha-beta filter."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class DepthSensorConfig:
    """Hydrostatics the firmware assumes (p = surface + rho g depth) and its velocity filter.

    filter_alpha: per-sample position gain of the alpha-beta filter at the autopilot rate; its beta is
    the critically damped alpha^2 / (2 - alpha). accel_tau_s: low-pass time constant of the acceleration
    estimate (telemetry only).
    """

    water_density_kgm3: float = 1000.0
    gravity_mps2: float = 9.80665
    surface_pressure_pa: float = 101325.0
    filter_alpha: float = 0.05
    accel_tau_s: float = 0.05


def depth_from_pressure(pressure_pa: float, cfg: DepthSensorConfig) -> float:
    """Depth (m, positive down) of an absolute pressure reading (Pa)."""
    return (pressure_pa - cfg.surface_pressure_pa) / (cfg.water_density_kgm3 * cfg.gravity_mps2)


class DepthEstimator:
    """Tracks depth, velocity and acceleration from readings at arbitrary (increasing) sim times.

    With a velocity from the sensor model it is used as is; without one an alpha-beta filter on depth
    provides it. Scalar floats only: this runs every autopilot tick.
    """

    def __init__(self, cfg: DepthSensorConfig) -> None:
        self.cfg = cfg
        self._alpha = cfg.filter_alpha
        self._beta = cfg.filter_alpha ** 2 / (2.0 - cfg.filter_alpha)
        self.depth_m = 0.0
        self.velocity_mps = 0.0
        self.accel_mps2 = 0.0
        self._t: float | None = None
        self._smoothing_dt_s = 0.0
        self._smoothing = 0.0

    def update(self, time_s: float, pressure_pa: float, velocity_mps: float | None) -> None:
        """Fold in one reading taken at time_s (s)."""
        measured = depth_from_pressure(float(pressure_pa), self.cfg)
        if self._t is None:
            self._t = time_s
            self.depth_m = measured
            self.velocity_mps = float(velocity_mps) if velocity_mps is not None else 0.0
            return
        dt = time_s - self._t
        if dt <= 0.0:
            return
        self._t = time_s
        v_old = self.velocity_mps
        if velocity_mps is None:
            predicted = self.depth_m + v_old * dt
            residual = measured - predicted
            self.depth_m = predicted + self._alpha * residual
            self.velocity_mps = v_old + self._beta * residual / dt
        else:
            self.depth_m = measured
            self.velocity_mps = float(velocity_mps)
        if abs(dt - self._smoothing_dt_s) > 1e-9:  # a steady rate's dt (us-grid times) differs only in its last bits
            self._smoothing_dt_s, self._smoothing = dt, 1.0 - math.exp(-dt / self.cfg.accel_tau_s)
        raw_accel = (self.velocity_mps - v_old) / dt
        self.accel_mps2 += (raw_accel - self.accel_mps2) * self._smoothing

    def hold(self, time_s: float) -> None:
        """A stale reading (sensor dropped out): keep the last estimate, restart timing when it returns."""
        self._t = None if self._t is None else time_s
