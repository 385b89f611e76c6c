"""CIRCLE, POSHOLD and MOTOR_DETECT on the depth axis, as ArduSub's mode_circle.cpp, mode_poshold.cpp and
mode_motordetect.cpp fly it."""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.firmware_rig import Rig

ACCEPTED = mavlink2.MAV_RESULT_ACCEPTED


def stick(rig: Rig, z: int, seconds: float) -> None:
    """MANUAL_CONTROL at 10 Hz, as a joystick streams it."""
    for _ in range(round(seconds * 10)):
        rig.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, z, 0, 0))
        rig.run(0.1)


@pytest.mark.parametrize("mode", ["CIRCLE", "POSHOLD"])
def test_circle_and_poshold_hold_the_depth_and_fly_the_pilots_climb_rate(mode):
    """Both hold the depth they were entered at with the stick neutral and descend at the pilot's rate past THR_DZ
    (ALT_HOLD's control_depth, set_pos_target_U_from_climb_rate); a ground station's depth target is not taken."""
    rig = Rig()
    rig.arm()
    rig.set_mode("GUIDED")
    rig.goal_global(2.0)
    rig.run_until(lambda r: r.events_of("arrival"), timeout_s=20.0)
    assert rig.ack(mavlink2.MAV_CMD_DO_SET_MODE, 1, {"CIRCLE": 7, "POSHOLD": 16}[mode]) == ACCEPTED
    hb = rig.received("HEARTBEAT")[-1]
    assert hb.base_mode & mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED
    entered = rig.z
    stick(rig, 500, 5.0)
    assert abs(rig.z - entered) < 0.02 and rig.ap.snapshot()["mode"] == mode
    rig.goal_global(6.0)
    assert any(t == f"Depth target ignored in {mode}" for t in rig.texts())
    stick(rig, 0, 3.0)                                  # full down
    assert rig.z > entered + 0.3 and rig.ap.snapshot()["v_d_mps"] > 0.1


def test_motor_detect_pulses_each_vertical_thruster_then_returns_and_disarms():
    """Still for 0.5 s, a 0.5 s pulse of one thruster's share at 1500 + 300 us, its velocity read: "Thruster N is
    ok!" for the vertical motors 5 and 6, "Motor direction detection is complete.", back to the mode before, disarmed;
    no depth control meanwhile (no plan flown)."""
    rig = Rig()
    assert rig.set_mode("ALT_HOLD") == ACCEPTED
    assert rig.set_mode("MOTOR_DETECT") == ACCEPTED
    rig.arm()
    assert math.isnan(rig.ap.snapshot()["target_depth_m"])              # no goal: no depth control
    assert rig.run_until(lambda r: not r.ap.snapshot()["armed"], timeout_s=30.0)
    texts = rig.texts()
    assert [t for t in texts if t.startswith(("Thruster", "Motor direction", "Bad", "Failed"))] == [
        "Thruster 5 is ok!", "Thruster 6 is ok!", "Motor direction detection is complete."]
    assert rig.ap.snapshot()["mode"] == "ALT_HOLD" and texts[-1] == "Disarming motors"
    pulses = {round(thrust, 6) for _, _, _, thrust in rig.trace if thrust}
    share = (300 - rig.config.motor_dead_band_us) / 400 / rig.config.power.thrusters * rig.config.thrust.max_n
    assert pulses == {round(share, 6)}


def test_motor_detect_without_thrust_tries_the_other_way_then_fails():
    """No response to either pulse (every thruster failed: the plant gets no thrust): "Bad thrust read", the other
    direction, "Failed! Please check Thruster 5 and frame setup!", then back to the mode before and disarmed."""
    rig = Rig()
    rig.thrust_factor = 0.0
    rig.set_mode("MOTOR_DETECT")
    rig.arm()
    assert rig.run_until(lambda r: not r.ap.snapshot()["armed"], timeout_s=30.0)
    motor_texts = [t for t in rig.texts() if t.startswith(("Thruster", "Motor direction", "Bad", "Failed"))]
    assert motor_texts == ["Bad thrust read, trying to push the other way...",
                           "Bad thrust read, trying to push the other way...",
                           "Failed! Please check Thruster 5 and frame setup!"]
    assert rig.ap.snapshot()["mode"] == "MANUAL"
