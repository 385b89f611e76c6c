"""ArduPilot's JSON SITL interface with uvsitl's plant as the physics: the servo packet, the vertical motors
of ArduSub's frames, one plant step per packet and the JSON line that answers it (the pure core of
`uvsitl physics`; uvsitl.physics.server is its socket).

The protocol is ArduPilot's libraries/SITL/SIM_JSON.cpp/.h (examples/JSON/readme.md). Each step the autopilot
sends a little-endian servo packet: uint16 magic, uint16 frame_rate (Hz, SIM_RATE_HZ), uint32 frame_count,
then uint16 pwm[16] (magic 18458) or pwm[32] (magic 29569, SERVO_32_ENABLE 1), and blocks until one JSON
line comes back (lockstep: its simulated time advances only by the replies). The reply carries the physics
time `timestamp` (s, absolute: ArduPilot takes the difference from the last one as its step, and a
timestamp that does not advance leaves its clock where it was), imu.gyro (rad/s) and imu.accel_body (the
specific force, m/s^2, body frame FRD: (0, 0, -g) at rest), position and velocity (NED, m and m/s, down =
depth), attitude (roll, pitch, yaw, rad) and optionally rng_1 (m; negative: nothing there, as
AP_RangeFinder_SITL reads it) and battery.voltage / battery.current. ArduPilot 4.7's parser finds each key
with strstr and reads its value right after `":` with atof or sscanf("[%f, %f, %f]"): no spaces after ':'
or ',', and a line must have a newline before it as well as after, so every reply starts with one (the first
of each ArduPilot run must, and after a restart the server cannot always tell which one that is).

Frame counts: the next count is a new step; the same count again is ArduPilot resending its packet after a
second without an answer (the answer is sent again, not the plant stepped twice); a smaller count is a
restarted ArduPilot, for which the plant starts over. The frame's time step is 1 / frame_rate, split into
physics substeps of at most 1 / physics_hz; the plant is uvsitl's (uvsitl.world.plant), each vertical T200 driven
by its own PWM (uvsitl.world.propulsion.pwm_propulsion_step), at level attitude with no rotation.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from enum import Enum

import numpy as np

from firmware_sim.control.energy import GRAVITY
from firmware_sim.errors import UvsitlError
from firmware_sim.jit import kernel
from firmware_sim.control.thrusters import PWM_NEUTRAL_US
from uvsitl.world.plant import PLANT, WAVES, PlantParams, surface_step
from uvsitl.world.propulsion import PLANT_STATE, pwm_propulsion_step
from uvsitl.world.rangefinder import Rangefinder

MAGIC_16, MAGIC_32 = 18458, 29569   # SIM_JSON.h's servo_packet_16 / servo_packet_32
_HEADER = struct.Struct("<HHI")      # magic, frame_rate, frame_count
CHANNELS = {MAGIC_16: 16, MAGIC_32: 32}
NO_RANGE_M = -1.0                    # rng_1 with no echo: AP_RangeFinder_SITL reports NoData for a negative distance


class PacketError(UvsitlError, ValueError):
    """A datagram that is not an ArduPilot servo packet (one line saying why)."""


@dataclass(frozen=True)
class ServoPacket:
    """One step's servo outputs: the frame rate (Hz), the autopilot's frame count, the PWM widths (us; 0: no
    pulse on that output)."""

    frame_rate_hz: int
    frame_count: int
    pwm_us: tuple[int, ...]


def parse_servo_packet(data: bytes) -> ServoPacket:
    """The servo packet in data (16 or 32 channels, by its magic); PacketError if it is none."""
    if len(data) < _HEADER.size:
        raise PacketError(f"servo packet of {len(data)} bytes: shorter than its {_HEADER.size}-byte header")
    magic, rate_hz, count = _HEADER.unpack_from(data)
    channels = CHANNELS.get(magic)
    if channels is None:
        raise PacketError(f"servo packet magic {magic}: expected {MAGIC_16} (16 channels) or {MAGIC_32} (32)")
    size = _HEADER.size + 2 * channels
    if len(data) != size:
        raise PacketError(f"servo packet of {len(data)} bytes: magic {magic} means {size}")
    if rate_hz == 0:
        raise PacketError("servo packet with frame_rate 0: no time step")
    return ServoPacket(rate_hz, count, struct.unpack_from(f"<{channels}H", data, _HEADER.size))


@dataclass(frozen=True)
class Frame:
    """An ArduSub frame's vertical thrusters: their outputs (0-based indices into the packet's pwm, SERVOn =
    index + 1 with ArduSub's default motor functions) and mounting (+1: PWM above 1500 us pushes down)."""

    name: str
    channels: tuple[int, ...]
    signs: tuple[int, ...]


# ArduPilot's libraries/AP_Motors/AP_Motors6DOF.cpp, setup_motors: SUB_FRAME_VECTORED has motors 5 and 6 as its
# vertical thrusters, SUB_FRAME_VECTORED_6DOF motors 5 to 8, each with throttle factor -1 (so a climb, throttle
# above mid, gives them PWM below 1500 us) and MOT_n_DIRECTION 1 by default: PWM above 1500 us pushes down.
# SIM_Submarine.cpp's thrusters for the two frames agree.
FRAMES = {frame.name: frame for frame in (Frame("vectored", (4, 5), (1, 1)),
                                          Frame("vectored_6dof", (4, 5, 6, 7), (1, 1, 1, 1)))}


def frame_for(name: str | None, thrusters: int) -> Frame:
    """The frame named (None: the one with the vehicle's count of vertical thrusters, energy.thrusters);
    UvsitlError when there is none, or the count is not the vehicle's."""
    by_count = {len(f.channels): f for f in FRAMES.values()}
    if name is None:
        if thrusters not in by_count:
            raise UvsitlError(f"energy.thrusters {thrusters}: no ArduSub frame has that many vertical thrusters "
                              f"({', '.join(f'{f.name}: {len(f.channels)}' for f in FRAMES.values())})")
        return by_count[thrusters]
    frame = FRAMES[name]
    if len(frame.channels) != thrusters:
        raise UvsitlError(f"--frame {name} has {len(frame.channels)} vertical thrusters but the vehicle has "
                          f"energy.thrusters {thrusters}"
                          + (f" (its frame is {by_count[thrusters].name})" if thrusters in by_count else ""))
    return frame


def vertical_pwm_us(packet: ServoPacket, frame: Frame) -> np.ndarray:
    """The PWM (us) each of the frame's vertical thrusters gets, as seen by a T200 mounted to push down above
    1500 us: a mirrored mount's width reflected about 1500 us, no pulse (0) read as 1500 us (an ESC without
    a signal turns nothing)."""
    widths = np.array([packet.pwm_us[c] for c in frame.channels], dtype=float)
    widths[widths == 0.0] = PWM_NEUTRAL_US
    return PWM_NEUTRAL_US + np.array(frame.signs, dtype=float) * (widths - PWM_NEUTRAL_US)


class Step(Enum):
    """What a servo packet asks of the plant, from its frame count and the last one answered."""

    NEW = "new"            # the next step
    REPEAT = "repeat"      # ArduPilot resent the last packet: answer it again
    RESTART = "restart"    # ArduPilot started over: so does the plant


def lockstep(last_count: int | None, count: int) -> Step:
    """The Step of a packet with frame count count after the last one answered (None: none yet)."""
    if last_count is None or count > last_count:
        return Step.NEW
    return Step.REPEAT if count == last_count else Step.RESTART


def substeps(frame_rate_hz: int, physics_hz: int) -> int:
    """Physics steps per frame: enough that none is longer than 1 / physics_hz (s)."""
    return max(1, math.ceil(physics_hz / frame_rate_hz))


@kernel
def fly_frame(t: float, z: float, v: float, pwm_us: np.ndarray, dt: float, steps: int, p: np.ndarray,
              x: np.ndarray, each_n: np.ndarray) -> tuple[float, float, float, float, float]:
    """(z m, v m/s, z'' m/s^2, thrust N, energy J) after `steps` surface_steps of dt (s) from time t (s), each
    thruster under its width pwm_us[i] (us) held over them: the T200s and battery of the plant row p
    (state x, PLANT_STATE, and each_n, one thrust a thruster, N, advanced in place); energy is what the
    battery gave over them. z'' is the frame's mean acceleration, its change of velocity over its time: what an
    IMU's delta velocity reports, the stop of a vehicle the waves push against the surface (or the floor)
    included, so the autopilot's estimator integrates the velocity the plant has."""
    q = p[PLANT.propulsion:WAVES]
    u = energy = 0.0
    v0 = v
    for i in range(steps):
        u = pwm_propulsion_step(pwm_us, dt, each_n, x, q)
        energy += x[PLANT_STATE.voltage_v] * x[PLANT_STATE.current_a] * dt
        z, v = surface_step(t + i * dt, z, v, u, dt, p)
    return z, v, (v - v0) / (steps * dt), u, energy


def _num(x: float) -> str:
    """A number as ArduPilot's atof and sscanf("%f") read it (shortest round-trip form)."""
    return repr(float(x))


def reply_line(time_s: float, depth_m: float, velocity_mps: float, accel_mps2: float, range_m: float | None,
               battery_v: float, battery_a: float) -> bytes:
    """The JSON answer to a servo packet (module docstring): the plant at time_s (s) with depth, velocity and
    acceleration (SI, + down), level and not rotating; the IMU's specific force z'' - g on the body's z;
    rng_1 the sonar's range (m; inf: no echo, sent as NO_RANGE_M; None: no sonar, left out); the battery."""
    rng = "" if range_m is None else f',"rng_1":{_num(NO_RANGE_M if math.isinf(range_m) else range_m)}'
    imu = f'"imu":{{"gyro":[0,0,0],"accel_body":[0,0,{_num(accel_mps2 - GRAVITY)}]}}'
    battery = f'"battery":{{"voltage":{_num(battery_v)},"current":{_num(battery_a)}}}'
    return (f'\n{{"timestamp":{_num(time_s)},{imu},"position":[0,0,{_num(depth_m)}],'
            f'"velocity":[0,0,{_num(velocity_mps)}],"attitude":[0,0,0]{rng},{battery}}}\n').encode()


class JsonPlant:
    """The plant answering one ArduPilot: a servo packet in, the JSON line out (no sockets, no clocks).

    Time is the frame count's: each new frame adds 1 / its frame_rate (counted as frames since the rate last
    changed, so it does not drift); a restart begins again at 0 with the plant at rest at the surface.
    """

    def __init__(self, plant: PlantParams, frame: Frame, physics_hz: int, rangefinder: Rangefinder | None) -> None:
        """plant: with T200s, as many as the frame has vertical thrusters; physics_hz: the shortest step's
        rate; rangefinder: the downward sonar (None: none fitted)."""
        self.plant, self.frame, self.physics_hz, self.rangefinder = plant, frame, physics_hz, rangefinder
        self.restarts = self.repeats = 0
        self.reset()

    def reset(self) -> None:
        """Back to the start: time 0, at rest at the surface, thrusters stopped, the battery at its start."""
        self.x = self.plant.start_state()
        self.each_n = np.zeros(len(self.frame.channels))
        self.z_m = self.v_mps = self.a_mps2 = self.thrust_n = self.energy_j = 0.0
        self.pwm_us = np.full(len(self.frame.channels), PWM_NEUTRAL_US)
        self.range_m: float | None = None
        self.last_count: int | None = None
        self._rate_hz, self._base_s, self._frames = 0, 0.0, 0
        self.time_s = 0.0
        self.reply = b""

    def answer(self, packet: ServoPacket) -> bytes:
        """The reply to packet: the last one again for a resent packet, else the plant after one more frame
        under its PWMs (from the start when ArduPilot restarted)."""
        step = lockstep(self.last_count, packet.frame_count)
        if step is Step.REPEAT:
            self.repeats += 1
            return self.reply
        if step is Step.RESTART:
            self.restarts += 1
            self.reset()
        self._fly(packet)
        self.last_count = packet.frame_count
        self.reply = reply_line(self.time_s, self.z_m, self.v_mps, self.a_mps2, self.range_m,
                                self.x[PLANT_STATE.voltage_v], self.x[PLANT_STATE.current_a])
        return self.reply

    def _fly(self, packet: ServoPacket) -> None:
        rate = packet.frame_rate_hz
        if rate != self._rate_hz:
            self._rate_hz, self._base_s, self._frames = rate, self.time_s, 0
        steps = substeps(rate, self.physics_hz)
        self.pwm_us = vertical_pwm_us(packet, self.frame)
        self.z_m, self.v_mps, self.a_mps2, self.thrust_n, energy = fly_frame(
            self.time_s, self.z_m, self.v_mps, self.pwm_us, 1.0 / (rate * steps), steps, self.plant.row, self.x,
            self.each_n)
        self.energy_j += energy
        self._frames += 1
        self.time_s = self._base_s + self._frames / rate
        if self.rangefinder is not None:
            self.range_m = self.rangefinder.range_m(self.time_s, self.z_m)

    def truth(self) -> dict:
        """The plant's state now, as `uvsitl physics` publishes it (Zenoh <prefix>/truth, Foxglove
        /vehicle/truth; docs/ardupilot.md): SI units, + down; range_m None without a sonar or an echo."""
        r, battery = self.range_m, PLANT_STATE.unpack(self.x)
        return {"time_s": self.time_s, "depth_m": self.z_m, "velocity_mps": self.v_mps, "accel_mps2": self.a_mps2,
                "thrust_n": self.thrust_n, "thrust_each_n": self.each_n.tolist(), "pwm_us": self.pwm_us.tolist(),
                "battery_voltage_v": battery.voltage_v, "battery_current_a": battery.current_a,
                "battery_remaining_pct": 100.0 * battery.charge, "energy_j": self.energy_j,
                "range_m": None if r is None or math.isinf(r) else r, "frame_count": self.last_count}
