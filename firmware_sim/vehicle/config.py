"""What the firmware is built from: the models, thrust bounds, failsafes, streams, sensors and rangefinder
the parameter table takes its defaults from, and how a configuration's sections map to them."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from firmware_sim.control.ardusub_psc import GUIDED_LIMITS, PscParams, SpeedLimits
from firmware_sim.control.energy import PowerModel
from firmware_sim.estimation.depth_estimate import DepthSensorConfig
from firmware_sim.estimation.rangefinder import RangefinderConfig
from firmware_sim.model import ControllerConfig, PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.vehicle.failsafe import FailsafeConfig
from firmware_sim.vehicle.position import Home, PositionConfig


@dataclass(frozen=True)
class StreamRates:
    """Default SR0_* rates in Hz (ArduSub's defaults), one a stream group (firmware_sim.gcs.stream_groups); 0
    switches a group off."""

    RAW_SENS: float = 2.0
    EXT_STAT: float = 2.0
    RC_CHAN: float = 2.0
    RAW_CTRL: float = 0.0
    POSITION: float = 3.0
    EXTRA1: float = 10.0
    EXTRA2: float = 10.0
    EXTRA3: float = 3.0
    PARAMS: float = 0.0
    ADSB: float = 0.0


STREAM_GROUPS: tuple[str, ...] = tuple(f.name for f in fields(StreamRates))  # the SR0_<group> of each rate


@dataclass(frozen=True)
class FirmwareConfig:
    """Everything the firmware is built from; the parameter table's defaults come from here.

    From a uvsitl Config: FirmwareConfig(vehicle=..., ..., sysid=..., **firmware_settings(config.data)).

    battery_wh: capacity (Wh) of a battery of battery_cells Li-ion cells; sysid: MAVLink system id;
    arrival_tolerance_m: how close to the goal after the planned arrival time counts as arrived;
    surface_depth_m: shallower than this is at the surface (ArduSub SURFACE_DEPTH);
    motor_dead_band_us: the ESCs' dead band (us either side of 1500) the motor output steps over
    (firmware_sim.control.thrusters.motor_pwm_us); position: home and the horizontal position source
    (firmware_sim.vehicle.position); psc: ArduSub's depth controller's parameters when it flies the depth axis
    (None: the EET and the SMC fly it), guided_limits its GUIDED and AUTO limits then (WPNAV_*).
    """

    vehicle: VehicleModel = field(default_factory=VehicleModel)
    thrust: ThrustConfig = field(default_factory=ThrustConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    power: PowerModel = field(default_factory=PowerModel)
    battery_wh: float = 200.0
    sysid: int = 1
    battery_cells: int = 4
    failsafe: FailsafeConfig = field(default_factory=FailsafeConfig)
    streams: StreamRates = field(default_factory=StreamRates)
    depth_sensor: DepthSensorConfig = field(default_factory=DepthSensorConfig)
    arrival_tolerance_m: float = 0.1
    surface_depth_m: float = 0.1
    motor_dead_band_us: float = 0.0
    rangefinder: RangefinderConfig = field(default_factory=RangefinderConfig)
    position: PositionConfig = field(default_factory=PositionConfig)
    psc: PscParams | None = None
    guided_limits: SpeedLimits = GUIDED_LIMITS


def firmware_settings(sections: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """FirmwareConfig keyword arguments from the `failsafe`, `streams`, `autopilot`, `sensors`, `rangefinder` and
    `position` config sections.

    The caller adds vehicle, thrust, controller, planner, power, battery_wh and sysid; the hydrostatics (and
    the sample noise the estimator's gate is in units of) come from the same `sensors` section the simulated
    sensor uses, so pressure converts back exactly.
    """
    f, a, s, r = sections["failsafe"], sections["autopilot"], sections["sensors"], sections["rangefinder"]
    position = sections["position"]
    return {
        "failsafe": FailsafeConfig(f["gcs_enable"], f["gcs_timeout"], f["gcs_sysid"], f["pilot_input"],
                                   f["pilot_timeout"], f["leak_enable"], f["batt_low_mah"], f["batt_low_act"],
                                   f["batt_crt_mah"], f["batt_crt_act"]),
        "streams": StreamRates(**{g: sections["streams"][g.lower()] for g in STREAM_GROUPS}),
        "depth_sensor": DepthSensorConfig(s["water_density"], s["gravity"], s["atmosphere_pa"],
                                          a["velocity_filter_alpha"], a["accel_filter_tau"], a["inertial_nav_tc"],
                                          s["pressure_noise_pa"] / (s["water_density"] * s["gravity"])),
        "battery_cells": a["battery_cells"],
        "arrival_tolerance_m": a["arrival_tolerance"],
        "surface_depth_m": a["surface_depth"],
        "motor_dead_band_us": motor_dead_band_us(sections),
        "rangefinder": RangefinderConfig(r["fitted"], r["min_range"], r["max_range"]),
        "position": PositionConfig(position["gps"], Home(*map(float, position["home"]))),
    }


def motor_dead_band_us(sections: Mapping[str, Mapping[str, Any]]) -> float:
    """The dead band (us) the motor output steps over: autopilot.motor_dead_band_us, none when ArduSub's depth
    controller flies (controller.kind ardusub: ArduSub's motors output the throttle's PWM as it is)."""
    return 0.0 if sections["controller"]["kind"] == "ardusub" else sections["autopilot"]["motor_dead_band_us"]
