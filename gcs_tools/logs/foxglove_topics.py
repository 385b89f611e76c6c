"""The Foxglove topics of a dive: names, JSON schemas, the MAVLink frame channel and the server address form.

A protocol definition, like gcs_tools.client.zenoh_keys: the vehicle side (uvsitl.links.foxglove_publisher, from the
autopilot's snapshots, events and plans) and the ground station (gcs_tools.logs.foxglove_mavlink, from MAVLink
messages) both build these messages, so a Foxglove layout (gcs_tools.logs.foxglove_layout) works on either.
docs/foxglove.md describes every field. Depth, velocity, acceleration and thrust are positive down; time_s
is the vehicle's time since boot (simulated time for uvsitl), non-finite numbers are null.
"""

from __future__ import annotations

import math
from typing import Any

from gcs_tools.errors import GcsError

STATE = "/vehicle/state"
PLAN = "/vehicle/plan"
EVENTS = "/vehicle/events"
TRUTH = "/vehicle/truth"
MAVLINK = "/mavlink"
TOPICS = (STATE, PLAN, EVENTS)  # a vehicle's JSON topics; MAVLINK is the MCAP-only channel of raw frames
TRUTH_TOPICS = (TRUTH,)  # a physics process's (`uvsitl physics`: the plant an outside autopilot flies)

# /mavlink: one message per MAVLink frame exactly as on the wire (v1 or v2, signature included), no schema.
# Neither Foxglove nor PlotJuggler decodes MAVLink, so the encoding is a name of our own; log time is when
# the frame was sent or received (wall clock), as a tlog stamps it.
MAVLINK_ENCODING = "mavlink"
MAVLINK_METADATA = {"framing": "one raw MAVLink v1/v2 frame per message", "dialect": "ardupilotmega"}

DEFAULT_HOST = "127.0.0.1"

# the parameters (ArduSub names) whose values /vehicle/state carries as the panels' bounds
BOUND_PARAMS: dict[str, str] = {"THR_MIN": "thrust_min_n", "THR_MAX": "thrust_max_n", "SMC_PHI": "phi_mps"}

_NUMBER_OR_NULL = {"type": ["number", "null"]}


def _fields(**fields: tuple[Any, str]) -> dict:
    """JSON-schema properties from name=(type, description)."""
    return {name: {**({"type": kind} if isinstance(kind, str) else kind), "description": text}
            for name, (kind, text) in fields.items()}


SCHEMAS: dict[str, dict] = {
    STATE: {
        "title": "uvsitl.VehicleState", "type": "object",
        "description": "the depth axis at one instant (SI units, positive down)",
        "properties": _fields(
            time_s=("number", "vehicle time since boot, s"),
            depth_m=("number", "estimated depth, m"),
            z_d_m=(_NUMBER_OR_NULL, "reference depth of the active plan, m (null without one)"),
            velocity_mps=("number", "vertical velocity, m/s"),
            v_d_mps=(_NUMBER_OR_NULL, "reference velocity, m/s"),
            a_d_mps2=(_NUMBER_OR_NULL, "reference acceleration, m/s^2"),
            thrust_n=(_NUMBER_OR_NULL, "commanded vertical thrust U, N"),
            thrust_min_n=(_NUMBER_OR_NULL, "lower thrust bound (THR_MIN), N"),
            thrust_max_n=(_NUMBER_OR_NULL, "upper thrust bound (THR_MAX), N"),
            s_mps=(_NUMBER_OR_NULL, "sliding variable s = de/dt + lambda e, m/s"),
            phi_mps=(_NUMBER_OR_NULL, "boundary layer phi of sat(s/phi) (SMC_PHI), m/s"),
            energy_j=(_NUMBER_OR_NULL, "electrical energy drawn since boot, J"),
            battery_remaining_pct=(_NUMBER_OR_NULL, "battery charge left, %"),
            battery_voltage_v=(_NUMBER_OR_NULL, "battery voltage, V"),
            mode=("string", "ArduSub flight mode name"),
            armed=("boolean", "motors armed")),
        "required": ["time_s", "depth_m", "velocity_mps", "mode", "armed"],
    },
    PLAN: {
        "title": "uvsitl.Plan", "type": "object",
        "description": "a new dive plan (from MAVLink: a depth goal a ground station sent; no plan details)",
        "properties": _fields(
            time_s=("number", "vehicle time the plan was made, s"),
            target_depth_m=("number", "goal depth, m"),
            arrival_s=(_NUMBER_OR_NULL, "planned arrival, vehicle time, s"),
            energy_j=(_NUMBER_OR_NULL, "electrical energy the plan is expected to take, J"),
            source=("string", "what asked for it (position_target_global_int, mission, surface, ...)"),
            text=("string", "the vehicle's STATUSTEXT about it"),
            plan=({"type": ["object", "null"]}, "planner, plan kind, t1, t2, t_end, v_max and segments[] "
                                                "(kind, t_start_s, t_end_s, z_start_m, z_end_m, v_start_mps, "
                                                "v_end_mps, thrust_n), as docs/zenoh.md")),
        "required": ["time_s", "target_depth_m"],
    },
    EVENTS: {
        "title": "uvsitl.Event", "type": "object",
        "description": "arming, mode changes, arrivals, failsafes, refusals, mission progress, STATUSTEXT",
        "properties": _fields(
            time_s=(_NUMBER_OR_NULL, "vehicle time of the event, s"),
            type=("string", "mode, arm, disarm, arrival, refusal, failsafe, mission or statustext"),
            text=("string", "what the vehicle said (STATUSTEXT)"),
            severity=("string", "MAVLink severity without its prefix: INFO, WARNING, ..."),
            mode=("string", "mode events: the new mode"),
            armed=("boolean", "arm and disarm events from MAVLink: armed afterwards")),
        "required": ["type"],
    },
    TRUTH: {
        "title": "uvsitl.Truth", "type": "object",
        "description": "the plant's true state under an outside autopilot's thrusters (SI units, positive down)",
        "properties": _fields(
            time_s=("number", "physics time since the autopilot started, s"),
            depth_m=("number", "true depth, m"),
            velocity_mps=("number", "true vertical velocity, m/s"),
            accel_mps2=("number", "true vertical acceleration, m/s^2"),
            thrust_n=("number", "thrust the vertical thrusters give together, N"),
            thrust_each_n=({"type": "array", "items": {"type": "number"}}, "each vertical thruster's thrust, N"),
            pwm_us=({"type": "array", "items": {"type": "number"}}, "each vertical thruster's PWM width, us"),
            battery_voltage_v=("number", "battery voltage, V"),
            battery_current_a=("number", "battery current, A"),
            battery_remaining_pct=("number", "battery charge left, %"),
            energy_j=("number", "electrical energy drawn since the start, J"),
            range_m=(_NUMBER_OR_NULL, "what the downward sonar reads, m (null: no echo, or none fitted)"),
            frame_count=("integer", "the autopilot's frame count of the servo packet answered")),
        "required": ["time_s", "depth_m", "velocity_mps", "thrust_n", "pwm_us"],
    },
}


class AddressError(GcsError, ValueError):
    """A Foxglove server address that is not [HOST:]PORT."""


def parse_address(text: str, option: str = "--foxglove") -> tuple[str, int]:
    """(host, port) of '[HOST:]PORT' ('[::1]:8765' for IPv6); the host is loopback when left out, port 0 any."""
    host, sep, port_text = text.strip().rpartition(":")
    host = host.strip("[]") if sep else DEFAULT_HOST
    if not port_text.isdigit() or int(port_text) > 65535 or (sep and not host):
        raise AddressError(f"{option} {text!r}: expected [HOST:]PORT with PORT in 0..65535, e.g. 8765")
    return host, int(port_text)


def bounds(params: dict[str, float]) -> dict[str, float | None]:
    """The state's bound fields from parameter values by name (None for those not known)."""
    return {field: finite_or_none(params.get(name)) for name, field in BOUND_PARAMS.items()}


def finite_or_none(x: float | None) -> float | None:
    """x, or None for NaN and infinities (JSON has no NaN)."""
    return x if x is not None and math.isfinite(x) else None
