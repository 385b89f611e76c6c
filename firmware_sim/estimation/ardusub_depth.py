"""ArduSub's depth as its depth controller sees it flying ArduPilot's SITL: the simulated barometer, ArduSub's
water-barometer reading of it with its re-zeroing at the surface, and the estimate fused from it and the
accelerometer, from the plant's true depth and acceleration (the emulation beside the real ArduSub).

The chain, from ArduPilot's source: AP_Baro_SITL samples the depth every 10 ms with a uniform noise of
+-SIM_BARO_RND (m) and makes a pressure of it with AP_Baro::SimpleUnderWaterAtmosphere's sea water (1024 kg/m^3
times 9.80665 m/s^2 a metre); ArduSub reads it 10 times a second (Sub::update_altitude) as a water barometer,
depth = (p - ground pressure) / (9800 Pa/m x BARO_SPEC_GRAV), and re-zeroes the ground pressure at the reading
whenever it reads above the surface (Sub::read_barometer). At the surface that ratchet ends at the lowest reading,
the noise's bound below the truth: ArduSub's depth then reads SIM_BARO_RND (and the two waters' ratio) deeper than
the plant, and its controller holds the vehicle that much shallow. EKF3's height fuses those readings with the
accelerometer; AP_InertialNav's complementary filter (firmware_sim.estimation.inertial_nav) at time constant tc_s
stands for it here. EKF3 takes each reading as made EK3_HGT_DELAY (60 ms) plus half its 12 ms step earlier than it
was read (AP_NavEKF3's readBaroData) and fuses it against its state of then, but the SITL's barometer has no delay
(SIM_BARO_DELAY 0): the estimate leads the vehicle, ~8 cm deep of it at 1.3 m/s in the real ArduSub's dataflash
logs (XKF1.PD against SIM2.PD). The filter here fuses each reading against its own depth height_delay_s before the
read likewise; replayed on the truth of six logged flights, 45 ms (not the 66 ms stamp: the rest is not traced)
and tc_s 2 s follow the logged EKF3 along the dive within 5-8 mm RMS (40-60 mm with no delay) and in the hold.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from firmware_sim.control.energy import GRAVITY
from firmware_sim.estimation.inertial_nav import compiled_inertial_update, inertial_gains
from firmware_sim.jit import kernel
from firmware_sim.layout import layout

SITL_SAMPLE_S = 0.01            # AP_Baro_SITL's sample period
SITL_ALTITUDE_STEP_M = 0.01     # SITL's altitude is whole centimetres, truncated towards zero (SIM_Aircraft)
READ_S = 0.1                    # Sub::update_altitude's period: the barometer read and the estimate's new sample
SITL_SEA_DENSITY_KGM3 = 1024.0  # AP_Baro::SimpleUnderWaterAtmosphere's water near the surface
FIRMWARE_PA_PER_M = 9800.0      # AP_Baro's water barometer, times BARO_SPEC_GRAV
RNG_MODULUS = 2 ** 31           # the noise's linear congruential generator (glibc's random_r TYPE_0 constants)
RNG_MULTIPLIER, RNG_INCREMENT = 1103515245, 12345


@dataclass(frozen=True)
class ArduSubDepth:
    """What shapes ArduSub's SITL depth: noise_m SIM_BARO_RND (m, the uniform noise's bound; ArduPilot's sub.parm
    0.02), spec_grav BARO_SPEC_GRAV, tc_s the estimate's time constant (s), height_delay_s how much earlier than
    it was read the estimate takes a reading to have been made (s, in [0, READ_S)): the two fitted to the real
    ArduSub's EKF3 (module docstring); seed the noise's (any integer)."""

    noise_m: float = 0.02
    spec_grav: float = 1.024
    tc_s: float = 2.0
    height_delay_s: float = 0.045
    seed: int = 1

    def __post_init__(self) -> None:
        if not 0.0 <= self.height_delay_s < READ_S:
            raise ValueError(f"height_delay_s must be in [0, {READ_S}) s, got {self.height_delay_s!r}")

    def row(self) -> np.ndarray:
        """The settings as the float row estimate_step reads (SENSING)."""
        return SENSING.pack(Sensing(self.noise_m, SITL_SEA_DENSITY_KGM3 * GRAVITY, FIRMWARE_PA_PER_M * self.spec_grav,
                                    self.height_delay_s, *inertial_gains(self.tc_s)))


class Sensing(NamedTuple):
    """estimate_step's constants: the noise's bound (m), the SITL's and the firmware's Pa a metre, how long
    before its read a reading is stamped (s), the filter's gains (inertial_nav.InertialGains)."""

    noise_m: float
    sitl_pa_per_m: float
    firmware_pa_per_m: float
    height_delay_s: float
    k1: float
    k2: float
    k3: float


class Estimate(NamedTuple):
    """estimate_step's state: pressures less the SITL's surface pressure (Pa), times on the plant's clock (s)."""

    ground_pa: float           # the firmware's ground pressure
    sample_pa: float           # the SITL barometer's last sample
    next_sample_s: float
    next_read_s: float
    rng: float                 # the noise generator's state, an integer below RNG_MODULUS
    reading_m: float           # the firmware's last depth reading and when it was read
    read_s: float
    stamp_depth_m: float       # the estimate's depth at the next reading's stamp, and the tick it was taken at
    stamp_s: float
    depth_m: float             # the estimate (inertial_update's state)
    velocity_mps: float
    accel_mps2: float
    correction_mps2: float
    last_s: float
    fused_s: float


SENSING = layout(Sensing)
ESTIMATE = layout(Estimate)


@kernel(inline=True)
def uniform_noise(rng: float) -> tuple[float, float]:
    """(a draw uniform in [-1, 1), the generator's next state) from its state rng."""
    nxt = (RNG_MULTIPLIER * int(rng) + RNG_INCREMENT) % RNG_MODULUS
    return 2.0 * nxt / RNG_MODULUS - 1.0, float(nxt)


@kernel(inline=True)
def sitl_depth_m(depth_m: float) -> float:
    """The depth (m) ArduPilot's SITL takes from the physics' position: its altitude in whole centimetres, the
    fraction dropped (towards the surface)."""
    return float(int(depth_m / SITL_ALTITUDE_STEP_M)) * SITL_ALTITUDE_STEP_M


@kernel(inline=True)
def water_depth_m(pressure_pa: float, ground_pa: float, firmware_pa_per_m: float) -> float:
    """ArduSub's depth (m, + down) of a pressure (Pa) under its ground pressure (Pa, the same origin)."""
    return (pressure_pa - ground_pa) / firmware_pa_per_m


def start_estimate(time_s: float, depth_m: float, velocity_mps: float, settings: ArduSubDepth) -> np.ndarray:
    """The state at time_s of a vehicle at depth_m, velocity_mps that was at rest at the surface long enough for
    the ground pressure's ratchet to reach the lowest reading there (noise_m below the truth), its estimate
    settled on its readings."""
    s = SENSING.unpack(settings.row())
    ground = -s.noise_m * s.sitl_pa_per_m
    sample = s.sitl_pa_per_m * sitl_depth_m(depth_m)
    reading = water_depth_m(sample, ground, s.firmware_pa_per_m)
    return ESTIMATE.pack(Estimate(ground, sample, time_s, time_s, float(settings.seed % RNG_MODULUS),
                                  reading, time_s, reading, -np.inf, reading, velocity_mps, 0.0, 0.0, time_s,
                                  time_s))


@kernel
def estimate_step(time_s: float, depth_m: float, accel_mps2: float, s: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """ArduSub's (depth m, velocity m/s), + down, at time_s of a vehicle at depth_m accelerating at accel_mps2 (the
    truth), its state row x (ESTIMATE) advanced in place: the SITL's samples due by then, the firmware's reading
    if one is due (the ground pressure re-zeroed when it reads above the surface) and the filter's tick, with the
    settings row s (SENSING). A reading is fused against the estimate's depth at its stamp, height_delay_s before
    its read (the depth at the first tick from then, to within a tick): inertial_update compares a reading with the
    depth now, so it is handed the reading moved by the estimate's travel since the stamp."""
    if x[ESTIMATE.stamp_s] < x[ESTIMATE.next_read_s] - s[SENSING.height_delay_s] <= time_s:
        x[ESTIMATE.stamp_depth_m], x[ESTIMATE.stamp_s] = x[ESTIMATE.depth_m], time_s
    while x[ESTIMATE.next_sample_s] <= time_s:
        u, x[ESTIMATE.rng] = uniform_noise(x[ESTIMATE.rng])
        x[ESTIMATE.sample_pa] = s[SENSING.sitl_pa_per_m] * (sitl_depth_m(depth_m) + s[SENSING.noise_m] * u)
        x[ESTIMATE.next_sample_s] += SITL_SAMPLE_S
    if x[ESTIMATE.next_read_s] <= time_s:
        reading = water_depth_m(x[ESTIMATE.sample_pa], x[ESTIMATE.ground_pa], s[SENSING.firmware_pa_per_m])
        if reading < 0.0:
            x[ESTIMATE.ground_pa] = x[ESTIMATE.sample_pa]
        x[ESTIMATE.reading_m] = reading + x[ESTIMATE.depth_m] - x[ESTIMATE.stamp_depth_m]
        x[ESTIMATE.read_s] = time_s
        x[ESTIMATE.next_read_s] += READ_S
    (x[ESTIMATE.depth_m], x[ESTIMATE.velocity_mps], x[ESTIMATE.accel_mps2], x[ESTIMATE.correction_mps2],
     x[ESTIMATE.last_s], x[ESTIMATE.fused_s]) = compiled_inertial_update(
        x[ESTIMATE.depth_m], x[ESTIMATE.velocity_mps], x[ESTIMATE.accel_mps2], x[ESTIMATE.correction_mps2],
        x[ESTIMATE.last_s], x[ESTIMATE.fused_s], time_s, accel_mps2, x[ESTIMATE.reading_m], x[ESTIMATE.read_s],
        s[SENSING.k1], s[SENSING.k2], s[SENSING.k3])
    return x[ESTIMATE.depth_m], x[ESTIMATE.velocity_mps]
