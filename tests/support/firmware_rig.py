"""A bench for the firmware alone: one Autopilot, the real plant, a depth sensor, and a pymavlink "GCS".

No sockets: every message is packed by a pymavlink MAVLink instance (sysid 255, the GCS) and decoded again
before the autopilot sees it, and everything the autopilot sends is packed and decoded the same way, so
field types, float32 rounding and string handling are what a ground station really gets.
"""

from __future__ import annotations

import random

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.autopilot import Autopilot
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.vehicle.readings import SensorReading
from uvsitl.world.plant import PlantParams, integrate

GCS_SYSID = 255
GCS_COMPID = mavlink2.MAV_COMP_ID_MISSIONPLANNER
RHO_G = 1000.0 * 9.80665
SURFACE_PA = 101325.0
SUB_MODE_NUMBERS = {**{name: number for number, name in mavutil.mode_mapping_sub.items()}, "MOTOR_DETECT": 20,
                    "SURFTRAK": 21}   # pymavlink's table stops at MANUAL


class Rig:
    """Autopilot at autopilot_hz, plant integrated with physics_steps RK4 steps per tick."""

    def __init__(self, config: FirmwareConfig | None = None, autopilot_hz: int = 200, physics_steps: int = 1,
                 stored_params: dict | None = None, stored_mission: list | None = None,
                 noise_pa: float = 0.0, plant: PlantParams | None = None) -> None:
        self.config = config or FirmwareConfig()
        self.enclosure = (SURFACE_PA, 15.0)   # what the board barometer reads (Pa, degC); set it to change that
        self.ap = Autopilot(self.config, stored_params=stored_params, stored_mission=stored_mission,
                            board_barometer=lambda time_s: self.enclosure)
        self.plant = plant or PlantParams.nominal(self.config.vehicle)
        self.plant_state = self.plant.start_state()
        self.dt = 1.0 / autopilot_hz
        self.physics_steps = physics_steps
        self.noise_pa = noise_pa
        self._rng = random.Random(1)
        self.gcs = mavlink2.MAVLink(None, GCS_SYSID, GCS_COMPID)
        self._decoder = mavlink2.MAVLink(None, 1, 1)
        self.k = 0
        self.t = 0.0
        self.z = 0.0
        self.v = 0.0
        self.thrust = 0.0
        self.depth_healthy = True
        self.thrust_factor = 1.0     # of the commanded thrust the plant gets (0: every thruster failed)
        self.sent: list[tuple[object, int | None]] = []
        self.events: list[dict] = []
        self.trace: list[tuple[float, float, float, float]] = []   # (t, z, v, thrust)
        self._drain()

    # ---- messages ----------------------------------------------------------------------------------------

    def _roundtrip(self, msg, mav: mavlink2.MAVLink):
        return self._decoder.decode(bytearray(msg.pack(mav)))

    def send(self, msg, link: int = 0) -> list:
        """Deliver msg as the GCS sent it on link; returns the decoded replies."""
        received = self._roundtrip(msg, self.gcs)
        replies = self.ap.handle_message(received, link, self.t)
        out = [self._roundtrip(r, mavlink2.MAVLink(None, 1, 1)) for r in replies]
        self._drain()
        return out

    def command(self, command: int, *params: float, as_int: bool = False, frame: int = 0,
                target: int = 1) -> list:
        """COMMAND_LONG (or COMMAND_INT, params 5/6 as x/y) to the vehicle; returns the replies (ACK first)."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        if as_int:
            msg = mavlink2.MAVLink_command_int_message(target, 1, frame, command, 0, 0, p[0], p[1], p[2], p[3],
                                                       int(p[4]), int(p[5]), p[6])
        else:
            msg = mavlink2.MAVLink_command_long_message(target, 1, command, 0, *p)
        return self.send(msg)

    def ack(self, command: int, *params: float, **kw) -> int:
        """The single COMMAND_ACK result of a command."""
        replies = self.command(command, *params, **kw)
        acks = [r for r in replies if r.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1 and acks[0].command == command
        return acks[0].result

    def arm(self) -> int:
        return self.ack(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def set_mode(self, name: str) -> int:
        return self.ack(mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                        SUB_MODE_NUMBERS[name])

    def goal_global(self, depth_m: float, type_mask: int = 0b110111111000, frame: int = 6,
                    where: tuple[int, int] | None = None) -> list:
        """SET_POSITION_TARGET_GLOBAL_INT with alt = -depth (frame 6: GLOBAL_RELATIVE_ALT_INT) at where (lat, lon
        degE7; None: the vehicle's own, home's, as a target ArduSub flies is sent)."""
        home = self.config.position.home
        lat, lon = (home.lat_e7, home.lon_e7) if where is None else where
        return self.send(mavlink2.MAVLink_set_position_target_global_int_message(
            0, 1, 1, frame, type_mask, lat, lon, -depth_m, 0, 0, 0, 0, 0, 0, 0, 0))

    def set_param(self, name: str, value: float, ptype: int = mavlink2.MAV_PARAM_TYPE_REAL32) -> list:
        """PARAM_SET from the GCS; the PARAM_VALUE echoes of name it caused, on its link or sent to every link."""
        before = len(self.sent)
        replies = self.send(mavlink2.MAVLink_param_set_message(1, 1, name.encode(), value, ptype))
        return [m for m in replies + [m for m, _ in self.sent[before:]]
                if m.get_type() == "PARAM_VALUE" and m.param_id == name]

    def heartbeat(self) -> None:
        self.send(mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))

    # ---- time --------------------------------------------------------------------------------------------

    def _drain(self) -> None:
        enc = mavlink2.MAVLink(None, 1, 1)
        self.sent.extend((self._roundtrip(m, enc), link) for m, link in self.ap.drain_outgoing())
        self.events.extend(self.ap.drain_events())

    def step(self) -> None:
        """One autopilot tick at the current time, then the plant up to the next tick."""
        pressure = SURFACE_PA + RHO_G * max(self.z, 0.0)
        if self.noise_pa:
            pressure += self._rng.gauss(0.0, self.noise_pa)
        reading = SensorReading(self.t, pressure, 15.0, None if self.noise_pa else self.v, self.depth_healthy)
        self.thrust = self.ap.tick(reading)
        self.trace.append((self.t, self.z, self.v, self.thrust))
        h = self.dt / self.physics_steps
        self.z, self.v, _ = integrate(self.t, self.z, self.v, float(self.thrust) * self.thrust_factor, h,
                                      self.physics_steps, self.plant.row, self.plant_state)
        self.k += 1
        self.t = self.k * self.dt
        self._drain()

    def run(self, seconds: float, gcs_heartbeat: bool = False) -> None:
        """Run for seconds of simulated time, optionally sending a GCS heartbeat every simulated second."""
        end = self.k + int(round(seconds / self.dt))
        next_hb = self.t
        while self.k < end:
            if gcs_heartbeat and self.t >= next_hb:
                self.heartbeat()
                next_hb += 1.0
            self.step()

    def run_until(self, predicate, timeout_s: float) -> bool:
        """Step until predicate(rig) holds or timeout_s of simulated time passes."""
        end = self.t + timeout_s
        while self.t < end:
            self.step()
            if predicate(self):
                return True
        return False

    # ---- what the GCS saw --------------------------------------------------------------------------------

    def received(self, msg_type: str) -> list:
        return [m for m, _ in self.sent if m.get_type() == msg_type]

    def texts(self) -> list[str]:
        return [m.text for m in self.received("STATUSTEXT")]

    def events_of(self, kind: str) -> list[dict]:
        return [e for e in self.events if e["type"] == kind]

    def clear(self) -> None:
        self.sent.clear()
        self.events.clear()

