"""The autopilot's side of missions: routes MISSION_* messages to the store and runs its executor in AUTO.

firmware_sim.gcs.mission (the mission engineer's) owns the protocol and the item semantics; this adapter
connects it to the autopilot's modes, clock, events and outgoing queue.
"""

from __future__ import annotations

from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.gcs.mission import MissionCommand, MissionStore

_SEVERITY_NAMES = {e: v.name.removeprefix("MAV_SEVERITY_") for e, v in mavlink2.enums["MAV_SEVERITY"].items()}


class MissionLink:
    """The mission store (item 0 is home) and its executor, started or resumed on entering AUTO."""

    def __init__(self, stored: list[dict] | None, max_depth_m: float, event: Callable[..., None],
                 home: tuple[int, int, float] = (0, 0, 0.0)) -> None:
        """home: item 0's latitude and longitude (degE7) and altitude (m above mean sea level), all 0 while
        the vehicle has no home."""
        lat_e7, lon_e7, alt_m = home
        self.store = MissionStore(max_depth_m, lat_e7, lon_e7, home_alt_m=alt_m)
        if stored:
            self.store.load_items(stored)
        self._event = event

    def handle(self, msg, link: int, now_s: float) -> list | None:
        """Replies to a mission message, or None if the store does not take it (not a mission message,
        or a MISSION_ITEM with current=2/3: a guided goto, for the autopilot)."""
        return self.store.handle(msg, link, now_s)

    def has_mission(self) -> bool:
        """ArduSub's AUTO needs home plus at least one command."""
        return len(self.store.items) >= 2

    def set_max_depth(self, depth_m: float) -> None:
        """FS_DEPTH_MAX changed: items deeper than depth_m (m) are refused at upload and skipped at run time."""
        self.store.max_depth_m = depth_m

    def enter_auto(self, now_s: float) -> None:
        """Start the mission, or resume it where it stopped (ArduSub's MIS_RESTART = 0)."""
        self.store.executor.resume(now_s)

    def leave_auto(self) -> None:
        """Pause the mission (leaving AUTO or disarming); enter_auto resumes it."""
        self.store.executor.stop()

    def update(self, now_s: float, depth_m: float, arrived: bool) -> MissionCommand | None:
        """One AUTO tick of the executor: the next goal when there is one, else None."""
        return self.store.executor.update(now_s, depth_m, arrived)

    @property
    def quiet(self) -> bool:
        """No upload in progress: drain_outgoing has nothing to send until a message or an update makes some."""
        return not self.store.uploading

    @property
    def awaiting_arrival(self) -> bool:
        """In AUTO, update does nothing until the guidance arrives (MissionExecutor.awaiting_arrival)."""
        return self.store.executor.awaiting_arrival

    def drain_outgoing(self, now_s: float) -> list[tuple[object, int | None]]:
        """Upload retries for their link, and the executor's reports (with their events) for every link, a
        DO_GRIPPER's action among them (gripper)."""
        out: list[tuple[object, int | None]] = list(self.store.tick(now_s))
        executor = self.store.executor
        if executor.actions:            # most ticks have none: nothing to drain, and that costs no call
            out.extend(self.gripper(action) for action in executor.drain_actions())
        for msg in executor.drain_messages() if executor.messages else ():
            out.append((msg, None))
            if msg.get_type() == "STATUSTEXT":
                self._event("mission", msg.text, _SEVERITY_NAMES.get(msg.severity, "INFO"))
            elif msg.get_type() == "MISSION_ITEM_REACHED":
                self._event("mission", f"Mission item {msg.seq} reached", "INFO", seq=msg.seq)
        return out

    def gripper(self, action: str) -> tuple[object, None]:
        """AP_Gripper's release or grab (action "release" or "grab"), from a mission's DO_GRIPPER or the
        command: the event "gripper" the SITL maps onto the plant, and AP_Gripper's STATUSTEXT for every link."""
        text = "Gripper load released" if action == "release" else "Gripper load grabbed"
        self._event("gripper", text, "INFO", action=action)
        return mavlink2.MAVLink_statustext_message(mavlink2.MAV_SEVERITY_INFO, text.encode()), None

    def current(self) -> tuple[int, int, int]:
        """MISSION_CURRENT's seq, total and mission_state."""
        s = self.store
        return s.current_seq, s.total, s.mission_state

    def items(self) -> list[dict]:
        """The stored mission (item 0 is home) as plain dicts, to persist."""
        return self.store.to_dicts()
