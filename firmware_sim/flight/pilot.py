"""The pilot's throttle (MANUAL_CONTROL z, 0..1000, 500 neutral, above climbs as in ArduSub): straight to the
thrusters in the manual modes, or a climb rate the depth reference follows in ALT_HOLD and SURFTRAK."""

from __future__ import annotations

import math
from collections.abc import Mapping

from firmware_sim.flight.mode_host import ModeHost
from firmware_sim.model import ThrustConfig, VehicleModel

PILOT_REACH = 0.9   # share of the thrust-bound terminal speed a pilot's rate may ask


def pilot_thrust(pilot_z: int, thrust: ThrustConfig) -> float:
    """Thrust U (N) of the throttle pilot_z over the thrust bounds: MANUAL, STABILIZE and ACRO's depth axis."""
    if pilot_z >= 500:
        return (pilot_z - 500) / 500.0 * thrust.min_n
    return (500 - pilot_z) / 500.0 * thrust.max_n


def pilot_climb_rate_mps(pilot_z: int, params: Mapping[str, float], vehicle: VehicleModel,
                         thrust: ThrustConfig) -> float:
    """The depth rate (m/s, + down) the throttle asks, as Sub::get_pilot_desired_climb_rate: 0 within THR_DZ of
    neutral (z 500 is PWM 1500, 0.8 PWM a unit), then linear to PILOT_SPEED_UP (PILOT_SPEED_DN, or UP when 0) at
    full stick, within 90 % of the speed the thrust bounds can hold against the drag (C^ v|v| = U - N^), so the
    reference never runs away from the vehicle."""
    top = 500.0 + params["THR_DZ"] / 0.8
    bottom = 500.0 - params["THR_DZ"] / 0.8
    if pilot_z > top:
        reach = math.sqrt(max(vehicle.N - thrust.min_n, 0.0) / vehicle.C)
        return -min(params["PILOT_SPEED_UP"] / 100.0 * (pilot_z - top) / (1000.0 - top), PILOT_REACH * reach)
    if pilot_z < bottom:
        speed_dn = params["PILOT_SPEED_DN"] or params["PILOT_SPEED_UP"]
        reach = math.sqrt(max(thrust.max_n - vehicle.N, 0.0) / vehicle.C)
        return min(speed_dn / 100.0 * (bottom - pilot_z) / bottom, PILOT_REACH * reach)
    return 0.0


def climb_rate_mps(host: ModeHost) -> float:
    """pilot_climb_rate_mps of the host's throttle, parameters and nominal models."""
    return pilot_climb_rate_mps(host.state.pilot_z, host.params.values, host.vehicle, host.thrust)


def fly_pilot_rate(host: ModeHost, t: float, rate_mps: float) -> float:
    """Thrust U (N) tracking a reference whose rate moves to rate_mps at PILOT_ACCEL_Z (ArduSub's
    set_pos_target_U_from_climb_rate); once it has stopped with the stick let go, it is held (a hold plan).
    The reference starts where the plan's was, or at the estimate without a plan (guidance's pilot)."""
    g = host.guidance
    ref = g.pilot
    if ref is None:
        if g.plan is not None:
            z_d, v_d, _ = g.tick_reference(t)
        else:
            z_d, v_d = host.state.depth_m, host.state.velocity_mps
        host.clear_plan()
        ref = g.pilot = [t, z_d, v_d]
    dt = t - ref[0]
    step = host.params.values["PILOT_ACCEL_Z"] / 100.0 * dt
    v_d = ref[2] + min(max(rate_mps - ref[2], -step), step)
    z_d = min(max(ref[1] + 0.5 * (ref[2] + v_d) * dt, 0.0), host.planner.max_depth_m)
    a_d = (v_d - ref[2]) / dt if dt > 0.0 else 0.0
    ref[:] = t, z_d, v_d
    if rate_mps == 0.0 and v_d == 0.0:
        g.pilot = None
        host.plan_goal(z_d, t, "hold")
        return host.track(t)
    return host.smc(t, z_d, v_d, a_d)
