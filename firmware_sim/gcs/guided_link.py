"""A ground station's GUIDED targets handled as GCS_MAVLINK_Sub handles them: SET_POSITION_TARGET_GLOBAL_INT and
_LOCAL_NED, a MISSION_ITEM guided goto and MAV_CMD_DO_REPOSITION, each a depth goal for the vehicle or a refusal
(what a target means: firmware_sim.gcs.guided_targets). GcsMavlink (firmware_sim.gcs.handlers) holds one."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.gcs import guided_targets as guided
from firmware_sim.gcs.frames import RELATIVE_FRAMES, depth_of_altitude
from firmware_sim.gcs.vehicle_api import Vehicle
from firmware_sim.vehicle.modes import Mode
from firmware_sim.vehicle.outbox import Outbox
from firmware_sim.vehicle.params import ParamTable
from firmware_sim.vehicle.state import VehicleState



def _e7(degrees: float) -> int:
    """MISSION_ITEM's degrees as degE7 (beyond any valid latitude when not finite)."""
    return round(degrees * 1e7) if math.isfinite(degrees) else 2**31


class GuidedLink:
    """The GUIDED target messages and command of one vehicle, acting through its Vehicle protocol."""

    def __init__(self, vehicle: Vehicle, state: VehicleState, params: ParamTable, outbox: Outbox) -> None:
        self.vehicle, self.state, self.params, self.outbox = vehicle, state, params, outbox

    def position_target_global_int(self, msg) -> None:
        """SET_POSITION_TARGET_GLOBAL_INT as GCS_MAVLINK_Sub: in ALT_HOLD the altitude alone (alt m up, its z not
        ignored) is the depth goal; in GUIDED the position, where it is (firmware_sim.gcs.guided_targets)."""
        mode, mask = self.state.mode, msg.type_mask
        if mode not in (Mode.GUIDED, Mode.ALT_HOLD):
            self.outbox.refuse(f"Depth target ignored in {mode.name}")
            return
        if mode == Mode.ALT_HOLD:
            if not mask & mavlink2.POSITION_TARGET_TYPEMASK_Z_IGNORE:
                self.vehicle.request_goal(-float(msg.alt), "position_target_global_int")
            return
        problem = guided.type_mask_problem(mask)
        target = guided.Refused(problem) if problem else guided.global_goal(
            msg.lat_int, msg.lon_int, float(msg.alt), msg.coordinate_frame, self.state, self._guided_radius_m())
        self._fly(target, "position_target_global_int")

    def position_target_local_ned(self, msg) -> None:
        """SET_POSITION_TARGET_LOCAL_NED in GUIDED: the position (m, NED), where it is."""
        if self.state.mode != Mode.GUIDED:
            self.outbox.refuse(f"Depth target ignored in {self.state.mode.name}")
            return
        problem = guided.type_mask_problem(msg.type_mask)
        target = guided.Refused(problem) if problem else guided.local_goal(
            float(msg.x), float(msg.y), float(msg.z), msg.coordinate_frame, self.state, self._guided_radius_m())
        self._fly(target, "position_target_local_ned")

    def _fly(self, target: guided.Goal | guided.Refused, source: str) -> int:
        """A target's depth goal flown, or its refusal said; the MAV_RESULT."""
        if isinstance(target, guided.Refused):
            self.outbox.refuse(target.reason, source=source)
            return mavlink2.MAV_RESULT_DENIED
        return self.vehicle.request_goal(target.depth_m, source)

    def guided_item(self, msg) -> list:
        """MISSION_ITEM(_INT) with current=2 (guided goto: its location a depth goal where it is, Sub::do_guided) or
        3 (an altitude change: its altitude alone), in GUIDED; MISSION_ITEM's x/y are degrees."""
        st = self.state
        if msg.current not in (2, 3):
            result = mavlink2.MAV_MISSION_UNSUPPORTED
        elif st.mode != Mode.GUIDED:
            self.outbox.refuse(f"Guided goto ignored in {st.mode.name}")
            result = mavlink2.MAV_MISSION_ERROR
        else:
            lat, lon = (msg.x, msg.y) if msg.get_type() == "MISSION_ITEM_INT" else (_e7(msg.x), _e7(msg.y))
            if msg.current == 3:
                lat, lon = st.lat_e7, st.lon_e7
            target = guided.global_goal(lat, lon, float(msg.z), msg.frame, st, self._guided_radius_m())
            accepted = self._fly(target, "guided_goto") == mavlink2.MAV_RESULT_ACCEPTED
            result = mavlink2.MAV_MISSION_ACCEPTED if accepted else mavlink2.MAV_MISSION_ERROR
        return [mavlink2.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(), result,
                                                     mavlink2.MAV_MISSION_TYPE_MISSION)]

    def reposition(self, frame: int, params: tuple[float, ...]) -> int:
        """GCS_MAVLINK_Sub::handle_command_int_do_reposition: DENIED outside GUIDED without the change-mode flag,
        for bad lat/lon, a frame without a depth and a location ArduSub's sanitize fills in (lat/lon 0,0, or a
        relative altitude 0: "here"); FAILED without a position (no destination), for a place the vehicle cannot
        reach (only its depth is flown) or a refused GUIDED; else GUIDED and ACCEPTED, disarmed too (where
        ArduSub's GUIDED drops the destination: nothing is flown)."""
        st, (_, p2, *_, x, y, z) = self.state, params
        change_mode = int(p2) & mavlink2.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE if math.isfinite(p2) else 0
        if st.mode != Mode.GUIDED and not change_mode:
            self.outbox.refuse("Reposition refused: not in GUIDED")
            return mavlink2.MAV_RESULT_DENIED
        if not (abs(x) <= guided.LAT_MAX_E7 and abs(y) <= guided.LON_MAX_E7) or depth_of_altitude(z, frame, 0.0) is None:
            self.outbox.refuse(f"Reposition refused: invalid lat/lon or frame {frame}")
            return mavlink2.MAV_RESULT_DENIED
        if (x == 0 and y == 0) or (frame in RELATIVE_FRAMES and z == 0):
            self.outbox.refuse("Reposition refused: lat/lon 0,0 or relative alt 0")
            return mavlink2.MAV_RESULT_DENIED
        if not st.has_position:
            self.outbox.refuse("Reposition refused: no position")
            return mavlink2.MAV_RESULT_FAILED
        target = guided.global_goal(int(x), int(y), z, frame, st, self._guided_radius_m())
        if isinstance(target, guided.Refused):
            self.outbox.refuse(target.reason, source="reposition")
            return mavlink2.MAV_RESULT_FAILED
        problem = self.vehicle.goal_problem(target.depth_m)
        if problem is not None:
            self.outbox.refuse(f"Depth goal refused: {problem}", source="reposition", depth_m=target.depth_m)
            return mavlink2.MAV_RESULT_DENIED
        if st.mode != Mode.GUIDED and self.vehicle.set_mode(Mode.GUIDED, "reposition") is not None:
            return mavlink2.MAV_RESULT_FAILED
        if not st.armed:
            return mavlink2.MAV_RESULT_ACCEPTED
        return self.vehicle.request_goal(target.depth_m, "reposition")

    def _guided_radius_m(self) -> float:
        """How near the vehicle (m, horizontally) a target must be to be a depth goal: WPNAV_RADIUS."""
        return self.params.values["WPNAV_RADIUS"] / 100.0
