"""Depth and vertical velocity from the external pressure sensor: hydrostatics, then whichever estimate the
readings allow: a perfect velocity as given (the ideal sensor), the accelerometer fused with the pressure
samples (firmware_sim.estimation.inertial_nav, the realistic sensors) or, with pressure alone, an alpha-beta filter."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from firmware_sim.estimation.inertial_nav import InertialGains, inertial_gains, inertial_update
from firmware_sim.layout import layout

PERFECT, INERTIAL, ALPHA_BETA = "perfect", "inertial", "alpha_beta"  # what the last reading was estimated with


class FilterState(NamedTuple):
    """The filters' state between readings (DepthEstimator.filter_state), for a shell that runs them compiled."""

    depth_m: float
    velocity_mps: float
    accel_mps2: float
    time_s: float | None      # the last reading's (None before the first)
    smoothing_dt_s: float     # the dt the acceleration's smoothing is for
    smoothing: float
    correction_mps2: float    # the accelerometer's bias correction
    sample_time_s: float      # the last fused pressure sample's


class FilterSettings(NamedTuple):
    """The constants of follow_reading, inertial_update and pressure_depth_m (DepthEstimator.filter_settings)."""

    surface_pa: float
    density_kgm3: float
    gravity_mps2: float
    alpha: float              # the alpha-beta filter's gains
    beta: float
    accel_tau_s: float        # the acceleration's time constant (s)
    inertial: bool            # the estimate is inertial
    gains: InertialGains


FILTER = layout(FilterState)
FILTER_SETTINGS = layout(FilterSettings)


@dataclass(frozen=True)
class DepthSensorConfig:
    """Hydrostatics the firmware assumes (p = surface + rho g depth) and its velocity filter.

    filter_alpha: per-sample position gain of the alpha-beta filter at the autopilot rate; its beta is
    the critically damped alpha^2 / (2 - alpha). accel_tau_s: low-pass time constant of the acceleration
    estimate (telemetry only). inertial_tc_s: time constant of the accelerometer and pressure fusion
    (firmware_sim.estimation.inertial_nav). noise_m: one sigma of a sample's depth noise (m), the unit of the
    estimator's height gate (firmware_sim.estimation.ekf_status).
    """

    water_density_kgm3: float = 1000.0
    gravity_mps2: float = 9.80665
    surface_pressure_pa: float = 101325.0
    filter_alpha: float = 0.05
    accel_tau_s: float = 0.05
    inertial_tc_s: float = 1.0
    noise_m: float = 0.0058


def depth_from_pressure(pressure_pa: float, cfg: DepthSensorConfig) -> float:
    """Depth (m, positive down) of an absolute pressure reading (Pa)."""
    return pressure_depth_m(float(pressure_pa), cfg.surface_pressure_pa, cfg.water_density_kgm3, cfg.gravity_mps2)


def pressure_depth_m(pressure_pa: float, surface_pa: float, density_kgm3: float, gravity_mps2: float) -> float:
    """Depth (m, positive down) of an absolute pressure (Pa) under the hydrostatics p = surface + rho g depth."""
    return (pressure_pa - surface_pa) / (density_kgm3 * gravity_mps2)


def follow_reading(depth_m: float, velocity_mps: float, accel_mps2: float, last_s: float, smoothing_dt_s: float,
                   smoothing: float, time_s: float, measured_m: float, velocity_in_mps: float, has_velocity: bool,
                   alpha: float, beta: float, accel_tau_s: float) -> tuple[float, float, float, float, float, float]:
    """The estimate (depth, velocity, accel, last reading's time, smoothing's dt, smoothing) after a reading of
    measured_m at time_s (s), the last one at last_s: the perfect velocity_in_mps when has_velocity, else the
    alpha-beta filter's; the acceleration low-passed at accel_tau_s. A reading not after the last is ignored.

    Plain floats: the per-tick path runs it as Python, firmware_sim.flight.fast_tick compiled (jit.kernel of it).
    """
    dt = time_s - last_s
    if dt <= 0.0:
        return depth_m, velocity_mps, accel_mps2, last_s, smoothing_dt_s, smoothing
    v_old = velocity_mps
    if has_velocity:
        depth_m, velocity_mps = measured_m, velocity_in_mps
    else:
        predicted = depth_m + v_old * dt
        residual = measured_m - predicted
        depth_m, velocity_mps = predicted + alpha * residual, v_old + beta * residual / dt
    if abs(dt - smoothing_dt_s) > 1e-9:  # a steady rate's dt (us-grid times) differs only in its last bits
        smoothing_dt_s, smoothing = dt, 1.0 - math.exp(-dt / accel_tau_s)
    raw_accel = (velocity_mps - v_old) / dt
    return depth_m, velocity_mps, accel_mps2 + (raw_accel - accel_mps2) * smoothing, time_s, smoothing_dt_s, smoothing


class DepthEstimator:
    """Tracks depth, velocity and acceleration from readings at arbitrary (increasing) sim times.

    With a velocity from the sensor model it is used as is; with an accelerometer reading the complementary
    filter fuses it with the pressure samples; with neither an alpha-beta filter on depth provides it.
    Scalar floats only: this runs every autopilot tick.
    """

    def __init__(self, cfg: DepthSensorConfig) -> None:
        self.cfg = cfg
        self._alpha = cfg.filter_alpha
        self._beta = cfg.filter_alpha ** 2 / (2.0 - cfg.filter_alpha)
        self._gains = inertial_gains(cfg.inertial_tc_s)
        self.depth_m = 0.0
        self.velocity_mps = 0.0
        self.accel_mps2 = 0.0
        self.source = PERFECT
        self._t: float | None = None
        self._smoothing_dt_s = 0.0
        self._smoothing = 0.0
        self._correction_mps2 = 0.0   # the accelerometer's estimated bias, negated
        self._sample_s = -math.inf    # the last fused pressure sample's time

    def update(self, time_s: float, pressure_pa: float, velocity_mps: float | None, accel_mps2: float | None = None,
               pressure_time_s: float | None = None) -> None:
        """Fold in one reading taken at time_s (s): its pressure sample taken at pressure_time_s (None: at time_s),
        a perfect velocity (m/s) or None, the accelerometer's vertical reading (m/s^2, + down) or None."""
        cfg = self.cfg
        measured = depth_from_pressure(pressure_pa, cfg)
        sample_s = time_s if pressure_time_s is None else pressure_time_s
        self.source = PERFECT if velocity_mps is not None else INERTIAL if accel_mps2 is not None else ALPHA_BETA
        if self._t is None:
            self._t = time_s
            self.depth_m = measured
            self.velocity_mps = float(velocity_mps) if velocity_mps is not None else 0.0
            self._sample_s = sample_s
            return
        if self.source == INERTIAL:
            (self.depth_m, self.velocity_mps, self.accel_mps2, self._correction_mps2, self._t,
             self._sample_s) = inertial_update(self.depth_m, self.velocity_mps, self.accel_mps2, self._correction_mps2,
                                               self._t, self._sample_s, time_s, float(accel_mps2), measured, sample_s,
                                               *self._gains)
            return
        (self.depth_m, self.velocity_mps, self.accel_mps2, self._t, self._smoothing_dt_s,
         self._smoothing) = follow_reading(self.depth_m, self.velocity_mps, self.accel_mps2, self._t,
                                           self._smoothing_dt_s, self._smoothing, time_s, measured,
                                           0.0 if velocity_mps is None else float(velocity_mps),
                                           velocity_mps is not None, self._alpha, self._beta, cfg.accel_tau_s)
        self._sample_s = sample_s

    def filter_settings(self) -> FilterSettings:
        """The constants the filters run with (pressure Pa, density kg/m^3, gravity m/s^2, time constant s)."""
        cfg = self.cfg
        return FilterSettings(surface_pa=cfg.surface_pressure_pa, density_kgm3=cfg.water_density_kgm3,
                              gravity_mps2=cfg.gravity_mps2, alpha=self._alpha, beta=self._beta,
                              accel_tau_s=cfg.accel_tau_s, inertial=self.source == INERTIAL, gains=self._gains)

    @property
    def filter_state(self) -> FilterState:
        """The filters' state (for a shell that runs them compiled)."""
        return FilterState(self.depth_m, self.velocity_mps, self.accel_mps2, self._t, self._smoothing_dt_s,
                           self._smoothing, self._correction_mps2, self._sample_s)

    @property
    def initialised(self) -> bool:
        """The estimate has had its first reading."""
        return self._t is not None

    def unfused_s(self, now_s: float) -> float:
        """Seconds (s) at now_s since the last pressure sample the estimate fused."""
        return now_s - self._sample_s

    def residual_m(self, pressure_pa: float) -> float:
        """The depth (m) of a pressure sample (Pa) less the estimate."""
        return depth_from_pressure(pressure_pa, self.cfg) - self.depth_m

    @filter_state.setter
    def filter_state(self, state: FilterState) -> None:
        self.depth_m, self.velocity_mps, self.accel_mps2 = state.depth_m, state.velocity_mps, state.accel_mps2
        self._t, self._smoothing_dt_s, self._smoothing = state.time_s, state.smoothing_dt_s, state.smoothing
        self._correction_mps2, self._sample_s = state.correction_mps2, state.sample_time_s

    def hold(self, time_s: float, accel_mps2: float | None = None) -> None:
        """A reading at time_s (s) without a usable pressure sample (the sensor dropped out).

        With the accelerometer's reading accel_mps2 (m/s^2, + down) and the inertial estimate running, dead-reckon
        on it without fusing a sample: depth and velocity drift with whatever bias the correction has not
        learnt, as AP_InertialNav's, which integrates the accelerometer every update and corrects only when a
        new baro reading arrives (check_baro). The sample that ends the dropout corrects as one after
        inertial_nav.MAX_FUSE_GAP_S. Otherwise (ideal sensor, alpha-beta filter) keep the last estimate and restart its
        timing when the sensor returns.
        """
        if self._t is None:
            return
        if accel_mps2 is None or self.source != INERTIAL:
            self._t = time_s
            return
        (self.depth_m, self.velocity_mps, self.accel_mps2, self._correction_mps2, self._t,
         self._sample_s) = inertial_update(self.depth_m, self.velocity_mps, self.accel_mps2, self._correction_mps2,
                                           self._t, self._sample_s, time_s, float(accel_mps2), self.depth_m,
                                           self._sample_s, *self._gains)  # a sample not newer: not fused
