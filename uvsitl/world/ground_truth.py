"""SIM_STATE: the plant's true state for ground stations and tests, as ArduPilot's SITL reports it.

ArduPilot streams SIM_STATE (SIM::sim_state_send) in the EXTRA1 group (MSG_SIMSTATE, with ATTITUDE); here
the SITL, which owns the plant, adds one to every tick at which the firmware streams ATTITUDE, so it keeps
SR0_EXTRA1's rate (10 Hz by default) and that ATTITUDE's time_boot_ms dates it (SIM_STATE has no time field).
Fields as ArduPilot fills them: alt the true altitude (m above mean sea level: home's, the water surface, less the
depth), vd the true vertical speed (m/s, down), lat/lon the vehicle's true degE7 (home's: it never moves
horizontally, whether or not its autopilot has a position source) in both the float fields (ArduPilot's quirk) and
lat_int/lon_int; attitude level (q = 1, 0, 0, 0), rates 0 (the plant has no attitude); xacc, yacc, zacc
the simulated accelerometer's body-frame specific force, SITL's accel_body: the plant's z'' less gravity
on the down axis (-9.81 m/s^2 at rest, level), 0 across (the plant moves only vertically).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.control.energy import GRAVITY
from firmware_sim.vehicle.position import Home

_ATTITUDE = mavlink2.MAVLINK_MSG_ID_ATTITUDE


def sim_state(depth_m: float, velocity_mps: float, accel_mps2: float,
              home: Home) -> mavlink2.MAVLink_sim_state_message:
    """SIM_STATE for the true depth (m, positive down), vertical velocity (m/s) and acceleration (m/s^2, both
    positive down) at home."""
    lat_e7, lon_e7 = home.lat_e7, home.lon_e7
    return mavlink2.MAVLink_sim_state_message(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, accel_mps2 - GRAVITY,
                                              0.0, 0.0, 0.0, float(lat_e7), float(lon_e7), home.alt_m - depth_m,
                                              0.0, 0.0, 0.0, 0.0, velocity_mps, lat_e7, lon_e7)


def with_truth(outgoing: list, depth_m: float, velocity_mps: float, accel_mps2: float, home: Home) -> list:
    """outgoing (the firmware's (message, link) pairs of one tick) with SIM_STATE after it when it streams
    ATTITUDE to every link; the truth is the plant's at that tick."""
    if any(msg.id == _ATTITUDE and link is None for msg, link in outgoing):
        return [*outgoing, (sim_state(depth_m, velocity_mps, accel_mps2, home), None)]
    return outgoing
