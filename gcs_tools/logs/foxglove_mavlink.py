"""The Foxglove topics of gcs_tools.logs.foxglove_topics built from MAVLink, so any vehicle (a real ArduSub too)
can be watched in Foxglove live (`uvgcs monitor --foxglove`) or from a log (`uvgcs log --mcap`).

/vehicle/state goes out at each GLOBAL_POSITION_INT (the depth sample), with the latest reference
(POSITION_TARGET_GLOBAL_INT), NAMED_VALUE_FLOAT SMC_S, THRUST_N and ENERGY_J (else BATTERY_STATUS for the
energy), SYS_STATUS's battery and PARAM_VALUE's bounds; /vehicle/events has the mode and arming changes
of the HEARTBEAT and every STATUSTEXT; /vehicle/plan the depth goals ground stations sent (MAVLink carries
no plan: arrival, energy and segments are null).
"""

from __future__ import annotations

import json
import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client.protocol.ardusub import (depth_goal, depth_state, energy_consumed_j, home_alt_m, is_armed,
                                               mode_name,
                                               named_value_name)
from gcs_tools.client.protocol.statustext import StatusText
from gcs_tools.logs import foxglove_topics as topics
from gcs_tools.logs.foxglove_sinks import FoxgloveSinks

NAMED_STATE = {"SMC_S": "s_mps", "THRUST_N": "thrust_n", "ENERGY_J": "energy_j"}


class MavlinkTopics:
    """Feed it one vehicle's messages (feed) and its ground stations' (feed_goal); each returns the
    (topic, message) pairs the message completes."""

    def __init__(self) -> None:
        self.time_s: float | None = None
        self._mode: tuple[str, bool] | None = None
        self._params: dict[str, float] = {}
        self._named_energy = False
        self._home_alt_m = 0.0     # from GLOBAL_POSITION_INT, for goals above mean sea level
        self._state: dict = {"z_d_m": None, "v_d_mps": None, "a_d_mps2": None, "thrust_n": None, "s_mps": None,
                             "energy_j": None, "battery_remaining_pct": None, "battery_voltage_v": None,
                             "mode": "UNKNOWN", "armed": False}

    def feed(self, msg) -> list[tuple[str, dict]]:
        """What one message from the vehicle adds: a state at each depth sample, events on changes."""
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None:
            self.time_s = boot_ms / 1000.0
        kind, st = msg.get_type(), self._state
        if kind == "GLOBAL_POSITION_INT":
            self._home_alt_m = home_alt_m(msg)
        if kind == "GLOBAL_POSITION_INT" and self.time_s is not None:
            state = depth_state(msg)
            return [(topics.STATE, {"time_s": self.time_s, "depth_m": state.depth_m,
                                    "velocity_mps": state.velocity_mps, **st, **topics.bounds(self._params)})]
        if kind == "POSITION_TARGET_GLOBAL_INT":
            st.update(z_d_m=topics.finite_or_none(-msg.alt), v_d_mps=topics.finite_or_none(msg.vz),
                      a_d_mps2=topics.finite_or_none(msg.afz))
        elif kind == "NAMED_VALUE_FLOAT" and named_value_name(msg) in NAMED_STATE:
            field = NAMED_STATE[named_value_name(msg)]
            self._named_energy |= field == "energy_j"
            st[field] = topics.finite_or_none(msg.value)
        elif kind == "BATTERY_STATUS" and not self._named_energy and (energy := energy_consumed_j(msg)) is not None:
            st["energy_j"] = energy
        elif kind == "SYS_STATUS":
            st.update(battery_remaining_pct=msg.battery_remaining if msg.battery_remaining >= 0 else None,
                      battery_voltage_v=msg.voltage_battery / 1000.0 if msg.voltage_battery != 0xFFFF else None)
        elif kind == "PARAM_VALUE":
            self._params[msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()] = msg.param_value
        elif kind == "STATUSTEXT":
            text = StatusText(self.time_s, msg.severity, msg.text)
            return [(topics.EVENTS, self._event("statustext", text.text, text.severity_name))]
        elif kind == "HEARTBEAT" and msg.get_srcComponent() == mavlink2.MAV_COMP_ID_AUTOPILOT1:
            return self._heartbeat(msg)
        return []

    def _heartbeat(self, msg) -> list[tuple[str, dict]]:
        mode, armed = mode_name(msg.custom_mode), is_armed(msg)
        previous, self._mode = self._mode, (mode, armed)
        self._state.update(mode=mode, armed=armed)
        out = []
        if previous is None or previous[0] != mode:
            out.append((topics.EVENTS, self._event("mode", f"Mode {mode}", mode=mode)))
        if previous is None or previous[1] != armed:
            out.append((topics.EVENTS, self._event("arm" if armed else "disarm", "Armed" if armed else "Disarmed",
                                                   armed=armed)))
        return out

    def _event(self, kind: str, text: str, severity: str = "INFO", **fields) -> dict:
        return {"type": kind, "time_s": self.time_s, "text": text, "severity": severity, **fields}

    def feed_goal(self, msg) -> list[tuple[str, dict]]:
        """A depth goal a ground station sent (SET_POSITION_TARGET_GLOBAL_INT, DO_REPOSITION) as /vehicle/plan."""
        depth_m = depth_goal(msg, self._home_alt_m)
        if depth_m is None or self.time_s is None or not math.isfinite(depth_m):
            return []
        source = "reposition" if msg.get_type() == "COMMAND_INT" else "position_target_global_int"
        return [(topics.PLAN, {"type": "plan", "time_s": self.time_s, "target_depth_m": depth_m, "arrival_s": None,
                               "energy_j": None, "source": source, "text": f"Goal {depth_m:.2f} m", "plan": None})]


def forward(sinks: FoxgloveSinks, pairs: list[tuple[str, dict]], log_time_ns: int) -> None:
    """Log the (topic, message) pairs MavlinkTopics returned, as strict JSON."""
    for topic, message in pairs:
        sinks.log(topic, json.dumps(message, separators=(",", ":"), allow_nan=False).encode(), log_time_ns)
