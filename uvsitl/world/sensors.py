"""What the firmware sees: the external depth sensor (a Blue Robotics Bar30) and the vertical accelerometer.

The firmware never reads the plant's state; it gets what a Bar30 would report (SCALED_PRESSURE2 in ArduSub)
and converts pressure back to depth itself, and what the autopilot's IMU measures along the vertical.

The Bar30 is an MS5837-30BA (TE Connectivity data sheet MS5837-30BA, rev. 10/2015 and C2 12/2019): its
compensated pressure P is an integer in 0.1 mbar (the data sheet's example P = 39998 is 3999.8 mbar), so a
reading moves in steps of 10 Pa, about 1 mm of water; ArduPilot's driver (libraries/AP_Baro/AP_Baro_MS5611.cpp,
which also serves the MS5837) computes that integer and multiplies it by 10 to Pa. It converts at OSR 1024 (to
keep the sensor's self-heating down), on a 10 ms timer that reads one conversion a slot: one temperature (D2)
then four pressures (D1), so 80 pressure samples a second in a 50 ms pattern (the 1024 OSR conversion takes at
most 2.28 ms, well inside its slot; here the temperature's is the last slot of five, so a sample exists from
t = 0). The driver's averaging of the D1 conversions between two of its updates and its jump filter are not
modelled: each sample is one conversion. Each sample carries
white noise of RMS sensors.pressure_noise_pa and is held until the next one. The default, 57 Pa (0.57 mbar),
is an estimate, not a data sheet figure: the data sheet states the resolution at OSR 8192 only (0.2 mbar RMS)
and we have not found its per-OSR table, so it is scaled to OSR 1024 as averaging white noise over an 8 times
shorter conversion: 0.2 mbar * sqrt(8192 / 1024) = 0.2 * 2.83 = 0.57 mbar.

The accelerometer reads the plant's true z'' plus a constant bias plus white noise of one-sided density
ND = sensors.accel_noise_density (the ICM-20602 of Pixhawk-class autopilots: 100 ug/sqrt(Hz), TDK DS-000176),
one sample a tick: sampled at f_s white noise fills the band up to the Nyquist f_s / 2, so a sample's standard
deviation is ND sqrt(f_s / 2) (0.0139 m/s^2 at 400 Hz). ArduPilot low-passes the accelerometer before its
estimators (INS_ACCEL_FILTER, a second-order filter at 20 Hz by default on Sub and Copter, AP_InertialSensor's
DEFAULT_ACCEL_FILTER): not modelled. It would cut a sample's deviation to about ND sqrt(1.11 * 20 Hz) but
leaves the density below 20 Hz as it is, and the depth estimate passes only far below it (its poles at
1 / TC, 0.16 Hz at TC = 1 s), so the estimate's noise is the same with or without it.

The noise is drawn in blocks of BLOCK_TICKS ticks, block b from numpy's default_rng((seed, 1, b)) (the bias
from default_rng((seed, 0))), indexed by the tick number: the per-tick path and the compiled spans
(uvsitl.sitl.fast_loop, cut at a block's end) read the same numbers, so their runs are the same bit for bit.
With sensors.ideal the reading is the exact pressure of the true depth with the true velocity, every tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from firmware_sim.layout import layout
from firmware_sim.vehicle.readings import SensorReading
from uvsitl.world.timeline import US_PER_S

BLOCK_TICKS = 4096          # ticks of noise drawn at once (about 10 s at 400 Hz)
SLOT_US = 10_000            # us, ArduPilot's MS56XX timer period: one conversion read a slot
TEMPERATURE_SLOT = 4        # of every 5 slots this one reads the temperature (D2), the others a pressure (D1)
SLOTS_PER_CYCLE = 5


@dataclass(frozen=True)
class DepthSensorModel:
    """Hydrostatics p = atmosphere_pa + water_density_kgm3 * gravity_mps2 * depth (Pa) and the sensors' errors.

    ideal: exact pressure and the true velocity (the defaults below then unused); pressure_noise_pa: RMS noise
    of a pressure sample; pressure_step_pa: its resolution (0: none); accel_noise_density: the accelerometer's
    white noise (m/s^2/sqrt(Hz)); accel_bias_mps2 plus accel_bias_std_mps2 times a draw from the seed: its
    bias (m/s^2, + down); imu_hz: its sample rate (the autopilot's); temperature_c: the water temperature
    reported with every reading; seed: the noise's.
    """

    water_density_kgm3: float = 1000.0
    gravity_mps2: float = 9.80665
    atmosphere_pa: float = 101325.0
    pressure_noise_pa: float = 57.0
    temperature_c: float = 15.0
    seed: int = 0
    ideal: bool = True
    pressure_step_pa: float = 10.0
    accel_noise_density: float = 0.00098
    accel_bias_mps2: float = 0.0
    accel_bias_std_mps2: float = 0.02
    imu_hz: int = 400

    @classmethod
    def from_section(cls, section: dict, imu_hz: int) -> DepthSensorModel:
        """The model from the `sensors:` configuration section, the IMU sampled at imu_hz (the autopilot rate)."""
        return cls(section["water_density"], section["gravity"], section["atmosphere_pa"],
                   section["pressure_noise_pa"], section["temperature_c"], section["seed"], section["ideal"],
                   section["pressure_step_pa"], section["accel_noise_density"], section["accel_bias_mps2"],
                   section["accel_bias_std_mps2"], imu_hz)

    @property
    def accel_noise_mps2(self) -> float:
        """Standard deviation (m/s^2) of one accelerometer sample: white noise of the density sampled at imu_hz
        fills the band up to the Nyquist frequency, so density * sqrt(imu_hz / 2) (the module docstring)."""
        return self.accel_noise_density * math.sqrt(self.imu_hz / 2.0)

    @property
    def accel_bias_total_mps2(self) -> float:
        """The accelerometer's bias (m/s^2): the set one plus the seed's draw."""
        draw = float(np.random.default_rng((self.seed, 0)).standard_normal())
        return self.accel_bias_mps2 + self.accel_bias_std_mps2 * draw


class SensorRow(NamedTuple):
    """What the sensors' functions read of a DepthSensorModel, its draws made (the row SENSOR)."""

    ideal: bool
    atmosphere_pa: float
    rho_g: float              # water density times gravity (Pa/m)
    pressure_noise_pa: float
    pressure_step_pa: float
    accel_bias_mps2: float    # the bias in all (DepthSensorModel.accel_bias_total_mps2)
    accel_noise_mps2: float   # a sample's standard deviation (DepthSensorModel.accel_noise_mps2)


class HeldSample(NamedTuple):
    """The Bar30's last sample, held until the next: its slot (-1: none yet), pressure_pa (Pa) and time_s (s), the
    row HELD in the compiled spans."""

    slot: int
    pressure_pa: float
    time_s: float


class NoiseDraws(NamedTuple):
    """A tick's standard normal draws (a row of noise_block's, NOISE): the accelerometer's, and the pressure
    sample's (used at the ticks a sample is taken)."""

    accel: float
    pressure: float


SENSOR = layout(SensorRow)
HELD = layout(HeldSample)
NOISE = layout(NoiseDraws)


def pressure_pa(depth_m: float, model: DepthSensorModel) -> float:
    """Absolute pressure (Pa) at depth_m (m, positive down); above the surface reads the atmosphere."""
    return pressure_at(float(depth_m), model.atmosphere_pa, model.water_density_kgm3 * model.gravity_mps2)


def pressure_at(depth_m: float, atmosphere_pa: float, rho_g: float) -> float:
    """Absolute pressure (Pa) at depth_m (m, positive down) in water of density times gravity rho_g (Pa/m).

    Plain floats: the per-tick path runs it as Python, uvsitl.sitl.fast_loop compiled (jit.kernel of it)."""
    return atmosphere_pa + rho_g * max(depth_m, 0.0)


def bar30_pressure(true_pa: float, noise_pa: float, step_pa: float) -> float:
    """One Bar30 sample (Pa) of the true pressure true_pa (Pa): plus the noise noise_pa (Pa), rounded to step_pa
    (Pa; 0: not rounded). Plain floats, compiled in uvsitl.sitl.fast_loop."""
    p = true_pa + noise_pa
    if step_pa > 0.0:
        return math.floor(p / step_pa + 0.5) * step_pa
    return p


def pressure_slot(time_us: int) -> int:
    """The driver's 10 ms slot holding time_us (us) when a pressure conversion is read in it, else -1 (the
    temperature's slot). Plain ints, compiled in uvsitl.sitl.fast_loop."""
    slot = time_us // SLOT_US
    return -1 if slot % SLOTS_PER_CYCLE == TEMPERATURE_SLOT else slot


def imu_accel(true_mps2: float, bias_mps2: float, noise_mps2: float, unit_noise: float) -> float:
    """The accelerometer's vertical reading (m/s^2): the true acceleration plus the bias plus noise_mps2 times a
    standard normal draw. Plain floats, compiled in uvsitl.sitl.fast_loop."""
    return true_mps2 + bias_mps2 + noise_mps2 * unit_noise


def noise_block(seed: int, block: int) -> np.ndarray:
    """The standard normal draws of ticks block * BLOCK_TICKS onwards: a NOISE row a tick."""
    return np.random.default_rng((seed, 1, block)).standard_normal((BLOCK_TICKS, NOISE.size))


class DepthSensor:
    """Samples the model: a reading per autopilot tick; realistic, the Bar30's held sample and the IMU's."""

    def __init__(self, model: DepthSensorModel) -> None:
        self.model = model
        self.row = SENSOR.pack(SensorRow(
            ideal=model.ideal, atmosphere_pa=model.atmosphere_pa, rho_g=model.water_density_kgm3 * model.gravity_mps2,
            pressure_noise_pa=model.pressure_noise_pa, pressure_step_pa=model.pressure_step_pa,
            accel_bias_mps2=model.accel_bias_total_mps2, accel_noise_mps2=model.accel_noise_mps2))  # for fast_loop
        self._values: SensorRow = SENSOR.unpack(self.row)  # the same as floats, for the per-tick path
        self._block_index = -1
        self._block = np.empty((0, NOISE.size))
        self.held = HeldSample(-1, model.atmosphere_pa, 0.0)

    def block(self, tick: int) -> tuple[int, np.ndarray]:
        """The first tick of the noise block holding tick, and that block (kept until the next is asked for)."""
        index = tick // BLOCK_TICKS
        if index != self._block_index:
            self._block_index, self._block = index, noise_block(self.model.seed, index)
        return index * BLOCK_TICKS, self._block

    def read(self, time_s: float, depth_m: float, velocity_mps: float, accel_mps2: float = 0.0) -> SensorReading:
        """What the firmware sees at time_s (s) for the true depth (m), velocity (m/s) and acceleration (m/s^2).

        Ideal, the exact pressure and the true velocity; else the Bar30's latest sample (a new one when time_s
        opens a pressure slot) and the accelerometer's reading, the velocity withheld (None).
        """
        model = self.model
        if model.ideal:
            return SensorReading(time_s, pressure_pa(depth_m, model), model.temperature_c, velocity_mps)
        row = self._values
        time_us = round(time_s * US_PER_S)
        tick = -(-time_us * model.imu_hz // US_PER_S)  # the tick at time_us (the first at or after it)
        first, block = self.block(tick)
        draws = block[tick - first].tolist()  # read by index, as a list: every tick
        slot = pressure_slot(time_us)
        if slot >= 0 and slot != self.held.slot:
            true_pa = pressure_at(float(depth_m), row.atmosphere_pa, row.rho_g)
            self.held = HeldSample(slot, bar30_pressure(true_pa, row.pressure_noise_pa * draws[NOISE.pressure],
                                                        row.pressure_step_pa), time_s)
        held = self.held
        accel = imu_accel(float(accel_mps2), row.accel_bias_mps2, row.accel_noise_mps2, draws[NOISE.accel])
        return SensorReading(time_s, held.pressure_pa, model.temperature_c, None, accel_mps2=accel,
                             pressure_time_s=held.time_s)
