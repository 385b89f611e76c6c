"""The simulated world built from a Config: the true plant, the depth sensor and the downward sonar.

The SITL, `uvsitl simulate` and the Monte-Carlo campaigns fly the same plant from the same sections, so it is
built here once; the world's other modules take plain values and sections, never a Config.
"""

from __future__ import annotations

import math

from firmware_sim.control.thrusters import thrust_limits_n
from firmware_sim.vehicle.config import motor_dead_band_us
from uvsitl.config import Config
from uvsitl.world.plant import PlantParams
from uvsitl.world.propulsion import Propulsion
from uvsitl.world.rangefinder import Rangefinder, RangefinderModel
from uvsitl.world.sensors import DepthSensor, DepthSensorModel
from uvsitl.world.waves import wave_components


def plant_from_config(config: Config, ideal_thrusters: bool = True) -> PlantParams:
    """The true plant: the vehicle's nominal values plus the `uncertainty` section (Eqs. 48-51) and the
    `environment` (steady current, seafloor, waves: uvsitl.world.waves). Ideal thrusters give the command saturated at
    what the configured thrusters give (firmware_sim.control.thrusters); otherwise the `thrusters` and `battery`
    sections' T200s and pack (uvsitl.world.propulsion), which saturate by themselves."""
    u, env = config["uncertainty"], config["environment"]
    thrust_min_n, thrust_max_n = thrust_limits_n(config.power())
    propulsion = Propulsion()
    if not ideal_thrusters:
        t, b, thrust, count = config["thrusters"], config["battery"], config.thrust(), config["energy"]["thrusters"]
        propulsion = Propulsion(count, thrust.max_n / count, thrust.min_n / count, t["dead_band_us"], t["spin_up_s"],
                                b["cells"], b["capacity_ah"], b["internal_resistance_ohm"],
                                config["energy"]["hotel_w"], b["charge"], motor_dead_band_us(config.data))
        thrust_min_n, thrust_max_n = -math.inf, math.inf
    waves = wave_components(env["wave_height_m"], env["wave_period_s"], env["wave_gamma"], env["wave_components"],
                            env["wave_seed"])
    return PlantParams.nominal(config.vehicle(), a=u["a"], disturbance_n=u["disturbance"],
                               omega=u["disturbance_omega"], phase=u["disturbance_phase"],
                               current_n=env["current_n"], thrust_min_n=thrust_min_n, thrust_max_n=thrust_max_n,
                               bottom_m=env["bottom_depth"], propulsion=propulsion, waves=waves)


def sensors_from_config(config: Config, imu_hz: int) -> tuple[DepthSensor, Rangefinder]:
    """What the SITL's firmware reads: the depth sensor and accelerometer (the `sensors` section, the IMU sampled at
    imu_hz, the autopilot's rate) and the downward sonar (the `rangefinder` section over environment.bottom_depth)."""
    return (DepthSensor(DepthSensorModel.from_section(config["sensors"], imu_hz)),
            Rangefinder(RangefinderModel.from_config(config["environment"], config["rangefinder"])))
