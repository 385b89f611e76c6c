"""Faults injected at run time from the vehicle's SIM_* parameters, as ArduPilot's SITL does (libraries/SITL).

The SIM_* parameters live in the firmware's table, so a ground station sets them with PARAM_SET and they
persist like any parameter, but the firmware never acts on them: the SITL process maps them here onto the
thrust the plant receives, an extra external force, and the depth sensor's reading. The names follow
ArduPilot where it has one (SIM_ENGINE_FAIL/MUL, SIM_BARO_RND/GLITCH/DISABLE/FREEZE); docs/faults.md has
the table.

The water current is a force, not a speed as ArduPilot's SIM_WIND_SPD: the depth plant is the force
balance A z'' + C z'|z'| + N = U + D (Eq. 37), and the SMC's design bound d (VEH_D) is a bound on that
force, so SIM_CUR_N and SIM_CUR_GUST_N compare directly with d. The gust is a sine of period
SIM_CUR_GUST_T, the shape of the paper's Eq. 51 disturbance, so its effect is reproducible and testable.

SIM_BUOYANCY is ArduPilot's (SITL.cpp, read by SIM_Submarine.cpp's calculate_buoyancy_acceleration, which
adds sitl->buoyancy / mass to gravity's cancelling acceleration): the vehicle's whole net buoyancy in N,
positive up, so it is the plant's N; its default is the configured vehicle.N. A buoyancy error the SMC was
not told about (its N^ stays VEH_N) is a steady force of vehicle.N - SIM_BUOYANCY (+ down).
A payload released by the gripper (MAV_CMD_DO_GRIPPER, in a mission or as a command: the firmware's
"gripper" event) raises N the same way by its weight in water (config payload.weight): drop_payload; a grab
takes it back: grab_payload.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

from firmware_sim.vehicle.readings import SensorReading
from uvsitl.world.sensors import DepthSensor


@dataclass(frozen=True)
class FaultSettings:
    """What the SIM_* values mean for the plant and the sensor (SI units, depth positive down).

    thrust_factor: delivered / commanded thrust; current_n, gust_n (N, + down), gust_period_s (s): the
    external force current_n + gust_n sin(2 pi t / gust_period_s); noise_m: std dev of the depth reading's
    noise; bias_m: offset of the depth reading; dropout: unhealthy, stale reading; freeze: the reading stuck
    at its last value while claiming healthy; leak: the leak detector reports water; buoyancy_n (N, + up):
    the plant's net buoyancy less the configured vehicle.N (SIM_BUOYANCY - vehicle.N plus a released
    payload's weight).
    """

    thrust_factor: float = 1.0
    current_n: float = 0.0
    gust_n: float = 0.0
    gust_period_s: float = 10.0
    noise_m: float = 0.0
    bias_m: float = 0.0
    dropout: bool = False
    freeze: bool = False
    leak: bool = False
    buoyancy_n: float = 0.0

    @property
    def moves_plant(self) -> bool:
        """The thrust or the external force differs from the fault-free plant."""
        return self.thrust_factor != 1.0 or self.current_n != 0.0 or self.gust_n != 0.0 or self.buoyancy_n != 0.0

    @property
    def touches_sensor(self) -> bool:
        """The reading differs from the fault-free sensor's."""
        return bool(self.noise_m or self.bias_m or self.dropout or self.freeze or self.leak)


def settings_from_params(p: Mapping[str, float], thrusters: int, vehicle_n: float,
                         released_n: float = 0.0) -> FaultSettings:
    """The fault settings of the parameter values p (by name) for a vehicle with `thrusters` vertical thrusters.

    SIM_ENGINE_MUL scales the thrusters in the SIM_ENGINE_FAIL bitmask; the thrust is shared equally, so
    the delivered fraction is (healthy + failed * mul) / thrusters. SIM_BARO_GLITCH is a height as in
    ArduPilot (+ reads shallower), hence a depth bias of -SIM_BARO_GLITCH. SIM_BUOYANCY is the net buoyancy,
    so the change is SIM_BUOYANCY - vehicle_n (N, the configured vehicle.N); released_n (N): the weight of a
    payload dropped, added to it.
    """
    failed = bin(int(p["SIM_ENGINE_FAIL"]) & ((1 << thrusters) - 1)).count("1")
    factor = (thrusters - failed + failed * p["SIM_ENGINE_MUL"]) / thrusters
    return FaultSettings(thrust_factor=factor, current_n=p["SIM_CUR_N"], gust_n=p["SIM_CUR_GUST_N"],
                         gust_period_s=p["SIM_CUR_GUST_T"], noise_m=p["SIM_BARO_RND"], bias_m=-p["SIM_BARO_GLITCH"],
                         dropout=bool(p["SIM_BARO_DISABLE"]), freeze=bool(p["SIM_BARO_FREEZE"]),
                         leak=bool(p["SIM_LEAK"]), buoyancy_n=p["SIM_BUOYANCY"] - vehicle_n + released_n)


def external_force_n(t_s: float, thrust_n: float, f: FaultSettings) -> float:
    """The force (N, + down) the plant gets at t_s (s) for a commanded thrust: the delivered thrust plus the hull's."""
    return thrust_n * f.thrust_factor + hull_force_n(t_s, f)


def hull_force_n(t_s: float, f: FaultSettings) -> float:
    """The force (N, + down) on the hull at t_s (s) that is not the thrusters', so not saturated: the current
    (steady plus gust) less the extra buoyancy (N becomes N + buoyancy_n in U + D - N)."""
    return f.current_n + f.gust_n * math.sin(2.0 * math.pi * t_s / f.gust_period_s) - f.buoyancy_n


def faulty_reading(true: SensorReading, held: SensorReading, f: FaultSettings, pa_per_m: float,
                   noise_m: float) -> SensorReading:
    """What the firmware sees: the fault-free reading `true`, the last reading delivered before a dropout or
    freeze began (`held`), and one noise sample noise_m (m) already scaled by f.noise_m.

    Dropout and freeze repeat `held`'s pressure (dropout flags it unhealthy); without a perfect velocity
    (None) the firmware's filter sees the frozen depth stand still, as it would a stuck sensor. Noise, like
    the sensor's own, withholds the perfect velocity.
    """
    if f.dropout or f.freeze:
        return true._replace(pressure_pa=held.pressure_pa, velocity_mps=None if f.freeze else held.velocity_mps,
                       depth_healthy=not f.dropout, leak=f.leak)
    velocity = None if f.noise_m else true.velocity_mps
    return true._replace(pressure_pa=true.pressure_pa + pa_per_m * (f.bias_m + noise_m), velocity_mps=velocity,
                   leak=f.leak)


class ParamSource(Protocol):
    """What the injector needs of the firmware (firmware_sim.autopilot.Autopilot has it)."""

    def params_version(self) -> int: ...

    def param_values(self) -> dict[str, float]: ...


class FaultInjector:
    """The SITL loop's fault layer: a depth sensor with the SIM_* faults and the force the plant receives.

    Re-reads the parameters only when their version changes, so a fault-free tick costs one comparison
    (the loop runs this at the autopilot rate, where a microsecond counts).
    """

    def __init__(self, sensor: DepthSensor, params: ParamSource, thrusters: int, vehicle_n: float,
                 payload_n: float = 0.0) -> None:
        self._sensor = sensor
        self._params = params
        self._thrusters, self._vehicle_n = thrusters, vehicle_n  # vehicle_n: the configured N (SIM_BUOYANCY's default)
        self._payload_n, self._released_n = payload_n, 0.0  # N in water: carried, and dropped so far
        self._version: int | None = None
        self._rng = random.Random(sensor.model.seed + 1)
        self._pa_per_m = sensor.model.water_density_kgm3 * sensor.model.gravity_mps2
        self._held: SensorReading | None = None
        self._held_after_span: tuple[float, float, float, float] | None = None  # hold_after_span's, not yet read
        self._settings = FaultSettings()
        self._touches_sensor = self._moves_plant = False

    @property
    def settings(self) -> FaultSettings:
        """The faults the parameters set now (re-read only when their version moved)."""
        version = self._params.params_version()
        if version != self._version:
            self._version = version
            f = self._settings = settings_from_params(self._params.param_values(), self._thrusters, self._vehicle_n,
                                                      self._released_n)
            self._touches_sensor, self._moves_plant = f.touches_sensor, f.moves_plant
        return self._settings

    @property
    def fault_free(self) -> bool:
        """No SIM_* fault set at the last read and no parameter changed since: until the next read, the firmware
        reads the sensor's own readings and the plant gets the commanded thrust (what uvsitl.sitl.fast_loop assumes).
        A changed parameter is not re-read here: the plant keeps the faults of the last read until the next
        one, as plant_inputs does."""
        return not (self._touches_sensor or self._moves_plant) and self._version == self._params.params_version()

    def drop_payload(self) -> None:
        """The gripper released the payload (payload.weight N in water, once): the vehicle is that much lighter
        from the next read on (the settings are re-read then, as after a parameter change)."""
        self._released_n, self._payload_n = self._released_n + self._payload_n, 0.0
        self._version = None

    def grab_payload(self) -> None:
        """The gripper grabbed the payload back (the one released, payload.weight N in water): the vehicle is
        that much heavier again from the next read on; a grab while carrying it changes nothing."""
        self._payload_n, self._released_n = self._payload_n + self._released_n, 0.0
        self._version = None

    def read(self, time_s: float, depth_m: float, velocity_mps: float, accel_mps2: float = 0.0) -> SensorReading:
        """The reading at time_s (s) for the true depth (m), velocity (m/s) and acceleration (m/s^2), with the
        faults now set.

        The loop reads once a tick, after serving the link, so this is where a changed SIM_* parameter is picked up.
        """
        f = self.settings
        if self._held_after_span is not None:
            if self._touches_sensor:  # a fault starts here: it holds the span's last reading
                self._held = self._sensor.read(*self._held_after_span)
            self._held_after_span = None
        true = self._sensor.read(time_s, depth_m, velocity_mps, accel_mps2)
        if not self._touches_sensor:
            self._held = true
            return true
        stuck = f.dropout or f.freeze
        noise = self._rng.gauss(0.0, f.noise_m) if f.noise_m and not stuck else 0.0
        out = faulty_reading(true, self._held or true, f, self._pa_per_m, noise)
        if not stuck:
            self._held = out
        return out

    def hold_after_span(self, time_s: float, depth_m: float, velocity_mps: float, accel_mps2: float) -> None:
        """A compiled span (fault-free) ended at time_s (s) on the true depth (m), velocity (m/s) and acceleration
        (m/s^2): its reading is what a fault starting at the next read holds, and is read then, only if one does
        (the span left the sensor's held sample as that read would find it)."""
        self._held_after_span = (time_s, depth_m, velocity_mps, accel_mps2)

    def plant_inputs(self, thrust_n: float, t_s: float) -> tuple[float, float]:
        """(thrust the thrusters are asked for, external force) (N, + down) for the commanded thrust at t_s (s),
        as force_n splits them: the plant saturates the first (a failed thruster scales a command within the
        limits, so scaling before or after saturating is the same) and adds the second."""
        if not self._moves_plant:
            return thrust_n, 0.0
        return thrust_n * self._settings.thrust_factor, hull_force_n(t_s, self._settings)

    def force_n(self, thrust_n: float, t_s: float) -> float:
        """The force on the hull (N, + down) for the commanded thrust at t_s (s): thrust faults and current,
        as set at the last read (the thrust being applied was commanded from that reading)."""
        delivered, external = self.plant_inputs(thrust_n, t_s)
        return delivered + external
