"""MOTOR_DETECT (mode_motordetect.cpp): each thruster pulsed in turn to see which way it pushes, then back to the
mode before and disarmed. No depth control at all: the thrusters are neutral but for the pulse, the vehicle
drifts with its buoyancy.

ArduSub pulses each of its motors at 1500 + 300 us for 0.5 s once the vehicle has been still for 0.5 s (the
gyro's |w|^2 under 0.01) and reads the rotation that follows; here the thrusters are the vertical ones (the
plant's one axis), still is the vertical acceleration's |a|^2 under 0.01 (m/s^2)^2, and a thruster's pulse is its
share of the thrust bound at that width, read as the vertical velocity it added. A good read says "Thruster N is
ok!" (N the motor number, 5 on for the vertical ones); none (the vehicle did not move: a failed thruster)
"Bad thrust read, trying to push the other way...", then the pulse the other way, and a second bad read ends
with "Failed! Please check Thruster N and frame setup!". A reversed read cannot happen: the simulated thrusters
are wired as the frame says (MOT_n_DIRECTION are 1, read-only).
"""

from __future__ import annotations

from dataclasses import dataclass

from firmware_sim.control.thrusters import FIRST_VERTICAL_SERVO, PWM_SPAN_US
from firmware_sim.flight.flight_modes import FlightMode
from firmware_sim.flight.mode_host import ModeHost
from firmware_sim.vehicle.modes import Mode

SETTLE_S = THRUST_S = 0.5        # s still before a pulse, s of pulse
STILL_ACCEL2 = 0.01              # (m/s^2)^2: ArduSub's gyro threshold, on the vertical acceleration
PULSE_US = 300.0                 # us from neutral, as ArduSub's 1500 + 300 * direction
DETECT_MPS = 0.05                # m/s of vertical velocity a pulse must add, in its direction, to be a good read


@dataclass
class _Test:
    """Where the detection is: state (settling, thrusting, done), the thruster (0-based among the vertical ones),
    the direction (1 down, -1 up), when the current state's timer started (s) and the velocity a pulse began at."""

    state: str = "settling"
    thruster: int = 0
    direction: int = 1
    since_s: float = 0.0
    start_mps: float = 0.0


class ModeMotorDetect(FlightMode):
    """mode_motordetect.cpp: the detection's state machine in navigate, its pulse in thrust; restarted whenever the mode is entered armed
    (disarmed, ArduSub's STANDBY: the thrusters neutral)."""

    mode = Mode.MOTOR_DETECT

    def __init__(self) -> None:
        self.test = _Test()

    def enter(self, host: ModeHost, t: float) -> None:
        host.clear_plan()
        self.test = _Test(since_s=t)

    def navigate(self, host: ModeHost, t: float) -> None:
        test, st = self.test, host.state
        if test.state == "settling":
            if st.accel_mps2 ** 2 > STILL_ACCEL2:
                test.since_s = t
            if t > test.since_s + SETTLE_S:
                test.state, test.since_s, test.start_mps = "thrusting", t, st.velocity_mps
        elif test.state == "thrusting" and t >= test.since_s + THRUST_S:
            self._detect(host, t)
        if test.state == "done":
            host.set_mode(host.previous_mode, "motor detection done")
            host.disarm("motor detection done")

    def thrust(self, host: ModeHost, t: float) -> float:
        host.smc_watch.reset()
        test = self.test
        if test.state != "thrusting":
            return 0.0
        st = host.state
        share = (PULSE_US - st.motor_dead_band_us) / (PWM_SPAN_US - st.motor_dead_band_us) / st.thrusters
        return test.direction * share * (host.thrust.max_n if test.direction > 0 else -host.thrust.min_n)

    def _detect(self, host: ModeHost, t: float) -> None:
        """ModeMotordetect's DETECTING: the next thruster after a good read, the other direction after a first bad
        one, done after the last thruster or a second bad read."""
        test, out = self.test, host.outbox
        number = FIRST_VERTICAL_SERVO + test.thruster
        test.state, test.since_s = "settling", t
        if (host.state.velocity_mps - test.start_mps) * test.direction > DETECT_MPS:
            out.announce("statustext", f"Thruster {number} is ok!", "INFO", thruster=number)
            test.thruster, test.direction = test.thruster + 1, 1
            if test.thruster >= host.state.thrusters:
                test.state = "done"
                out.announce("statustext", "Motor direction detection is complete.", "WARNING")
            return
        out.announce("statustext", "Bad thrust read, trying to push the other way...", "INFO", thruster=number)
        if test.direction < 0:
            test.state = "done"
            out.announce("statustext", f"Failed! Please check Thruster {number} and frame setup!", "WARNING",
                         thruster=number)
        test.direction = -1
