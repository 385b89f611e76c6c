"""The vehicle's state as the autopilot keeps it and its telemetry reports it: one object, updated in place every
tick (SI units), that the GCS side reads."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.estimation.ekf_status import EkfStatus
from firmware_sim.vehicle.modes import Mode


def boot_us(time_s: float) -> int:
    """The firmware's clock at time_s (s since boot) in whole us, what every stamp it sends is taken from (as
    ArduSub's from AP_HAL::micros64: ms = us // 1000, TIMESYNC's ns = us * 1000). Rounded: the ticks fall on whole
    us, and a float product truncated falls a unit short at some of them (265.335 s * 1e9 is 265334999999 ns), so
    two stamps of one tick would disagree by a ms."""
    return round(time_s * 1e6)


@dataclass(slots=True)
class VehicleState:
    """Latest state the streams report, updated in place every autopilot tick (SI units)."""

    time_s: float = 0.0
    depth_m: float = 0.0
    velocity_mps: float = 0.0
    accel_mps2: float = 0.0
    pressure_pa: float = 101325.0
    temperature_c: float = 15.0
    enclosure_pa: float = 101325.0   # the board barometer inside the dry enclosure (SCALED_PRESSURE)
    enclosure_c: float = 15.0
    depth_healthy: bool = True
    leak: bool = False
    thrust_n: float = 0.0
    thrust_min_n: float = -100.0
    thrust_max_n: float = 100.0
    thrusters: int = 2
    motor_dead_band_us: float = 0.0
    s_mps: float = 0.0
    z_d_m: float = math.nan
    v_d_mps: float = 0.0
    a_d_mps2: float = 0.0
    target_depth_m: float = math.nan
    mode: Mode = Mode.MANUAL
    armed: bool = False
    critical: bool = False
    battery_failsafe: bool = False
    prearm_ok: bool = True    # the pre-arm checks pass (ArduPilot's AP_Notify::flags.pre_arm_check)
    prearm_enabled: bool = True
    energy_j: float = 0.0
    consumed_mah: float = 0.0
    current_a: float = 0.0
    voltage_v: float = 0.0
    remaining_pct: float = 100.0
    pilot_z: float = 500.0    # the throttle channel in MANUAL_CONTROL's z units (0..1000, 500 neutral), the gain in it
    pilot_gain: float = 0.5   # the joystick's gain (firmware_sim.flight.joystick), NAMED_VALUE_FLOAT PilotGain
    has_position: bool = False   # a horizontal position source knows lat_e7, lon_e7 (firmware_sim.vehicle.position)
    lat_e7: int = 0       # the vehicle's horizontal position (degE7, 0 unknown): fixed, the depth axis is all it flies
    lon_e7: int = 0
    home_alt_m: float = 0.0   # the water surface's altitude (m above mean sea level), home's
    yaw_rad: float = 0.0      # the heading (rad, -pi..pi, 0 north): home's, the plant has no yaw
    ekf: EkfStatus = EkfStatus()   # what the estimate knows (firmware_sim.estimation.ekf_status)
    mission_seq: int = 0
    mission_total: int = 0
    mission_state: int = mavlink2.MISSION_STATE_NO_MISSION
    rangefinder: bool = False  # a downward rangefinder is configured (RNGFND1_TYPE not 0)
    range_m: float | None = None   # its latest reading (m; math.inf: no echo), None: none yet
    range_min_m: float = 0.5   # RNGFND1_MIN_CM, RNGFND1_MAX_CM in m
    range_max_m: float = 30.0
    range_target_m: float | None = None   # SURFTRAK's distance to hold above the seafloor (m), None: none

    @property
    def time_boot_us(self) -> int:
        return boot_us(self.time_s)

    @property
    def time_boot_ms(self) -> int:
        return boot_us(self.time_s) // 1000

    @property
    def alt_msl_m(self) -> float:
        """The vehicle's altitude above mean sea level (m): home's less the depth."""
        return self.home_alt_m - self.depth_m

    @property
    def system_status(self) -> int:
        """STANDBY disarmed, ACTIVE armed, CRITICAL in any failsafe (GCS_MAVLINK_Sub::vehicle_system_status)."""
        if self.critical:
            return mavlink2.MAV_STATE_CRITICAL
        return mavlink2.MAV_STATE_ACTIVE if self.armed else mavlink2.MAV_STATE_STANDBY
