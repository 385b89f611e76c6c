"""The firmware's reactions to injected faults, as ArduSub's (failsafe.cpp: failsafe_sensors_check,
failsafe_leak_check; mode.cpp: depth-holding modes need the depth sensor). No sockets: the fault rig."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle.failsafe import LEAK_WARN_PERIOD_S
from tests.support.fault_rig import FaultRig
from tests.support.firmware_rig import Rig

SIM_NAMES = ("SIM_ENGINE_FAIL", "SIM_ENGINE_MUL", "SIM_BARO_RND", "SIM_BARO_GLITCH", "SIM_BARO_DISABLE",
             "SIM_BARO_FREEZE", "SIM_CUR_N", "SIM_CUR_GUST_N", "SIM_CUR_GUST_T", "SIM_LEAK")


def dived(depth_m: float = 5.0, mode: str = "GUIDED") -> FaultRig:
    """Armed, at depth_m after a GUIDED dive, then in `mode`, events and messages cleared."""
    rig = FaultRig(autopilot_hz=100, physics_steps=10)
    assert rig.arm() == mavlink2.MAV_RESULT_ACCEPTED
    assert rig.set_mode("GUIDED") == mavlink2.MAV_RESULT_ACCEPTED
    rig.goal_global(depth_m)
    rig.run(rig.events_of("plan")[-1]["arrival_s"] - rig.t + 2.0)
    if mode != "GUIDED":
        assert rig.set_mode(mode) == mavlink2.MAV_RESULT_ACCEPTED
    rig.clear()
    return rig


def heartbeat(rig: Rig):
    """The next HEARTBEAT the vehicle sends (1 Hz)."""
    seen = len(rig.received("HEARTBEAT"))
    assert rig.run_until(lambda r: len(r.received("HEARTBEAT")) > seen, 2.0)
    return rig.received("HEARTBEAT")[-1]


def test_sim_parameters_are_listed_off_by_default_and_range_checked():
    rig = FaultRig()
    values = rig.ap.param_values()
    assert set(SIM_NAMES) <= set(values)
    assert rig.faults.settings.moves_plant is False and rig.faults.settings.touches_sensor is False
    before = values["SIM_ENGINE_MUL"]
    echo = rig.set_param("SIM_ENGINE_MUL", 1.5)
    assert echo and echo[-1].param_value == before
    assert any("SIM_ENGINE_MUL" in t and "outside" in t for t in rig.texts())
    bits = (1 << rig.config.power.thrusters) - 1
    assert rig.set_param("SIM_ENGINE_FAIL", bits)[-1].param_value == bits
    assert rig.set_param("SIM_ENGINE_FAIL", bits + 1)[-1].param_value == bits
    assert rig.ap.drain_changed_params() == {"SIM_ENGINE_FAIL": bits}


def test_the_firmware_itself_ignores_sim_parameters():
    """Without the SITL's fault layer a SIM_ value changes nothing: the firmware never reads them."""
    rig = Rig(autopilot_hz=100)
    rig.arm()
    rig.set_mode("ALT_HOLD")
    rig.set_param("SIM_BARO_DISABLE", 1)
    rig.run(1.0)
    assert rig.ap.snapshot()["mode"] == "ALT_HOLD" and rig.ap.snapshot()["failsafe"] == []


@pytest.mark.parametrize("mode", ["GUIDED", "ALT_HOLD", "SURFACE"])
def test_a_depth_sensor_dropout_drops_out_of_depth_holding_modes_and_keeps_them_refused(mode):
    rig = dived(mode=mode)
    rig.set_param("SIM_BARO_DISABLE", 1)
    rig.run(0.5)
    assert rig.ap.snapshot()["mode"] == "MANUAL"
    assert "Depth sensor error!" in rig.texts()
    assert heartbeat(rig).system_status == mavlink2.MAV_STATE_CRITICAL
    for refused in ("ALT_HOLD", "GUIDED", "SURFACE"):
        assert rig.set_mode(refused) == mavlink2.MAV_RESULT_FAILED
    assert rig.ap.snapshot()["mode"] == "MANUAL"
    rig.set_param("SIM_BARO_DISABLE", 0)
    rig.run(0.5)
    assert rig.ap.snapshot()["failsafe"] == []
    assert rig.set_mode("ALT_HOLD") == mavlink2.MAV_RESULT_ACCEPTED


def test_a_dropped_out_sensor_refuses_arming():
    rig = FaultRig(autopilot_hz=100)
    rig.set_param("SIM_BARO_DISABLE", 1)
    rig.run(0.5)
    assert rig.arm() == mavlink2.MAV_RESULT_FAILED
    assert "PreArm: Depth sensor error" in rig.texts()


def test_a_frozen_sensor_claims_health_so_the_firmware_holds_a_stale_depth():
    """ArduSub cannot tell a stuck reading from a still vehicle either: the mode stays, the estimate stops."""
    rig = dived(depth_m=5.0)
    rig.set_param("SIM_BARO_FREEZE", 1)
    frozen = rig.ap.snapshot()["depth_m"]
    rig.goal_global(8.0)
    rig.run(10.0)
    snap = rig.ap.snapshot()
    assert snap["mode"] == "GUIDED" and snap["failsafe"] == []
    assert snap["depth_m"] == pytest.approx(frozen, abs=1e-6)
    assert rig.z > frozen + 1.0            # the vehicle moved on while the firmware saw nothing


def test_a_bias_moves_the_held_depth_by_the_glitch():
    """SIM_BARO_GLITCH is a height (+ reads shallower): holding the reading at the goal puts the vehicle deeper."""
    rig = dived(depth_m=5.0)
    glitch = 0.1
    rig.set_param("SIM_BARO_GLITCH", glitch)
    rig.run(20.0)
    assert rig.ap.snapshot()["depth_m"] == pytest.approx(5.0, abs=0.02)
    assert rig.z == pytest.approx(5.0 + glitch, abs=0.02)


def test_noise_reaches_the_firmware_which_filters_it():
    rig = dived(depth_m=5.0)
    sigma = 0.05
    rig.set_param("SIM_BARO_RND", sigma)
    readings = []
    for _ in range(500):
        readings.append(rig.faults.read(rig.t, rig.z, rig.v))
        rig.step()
    assert all(r.velocity_mps is None for r in readings)   # with noise the firmware must estimate velocity
    depths = [(r.pressure_pa - 101325.0) / (1000.0 * 9.80665) for r in readings]
    mean = sum(depths) / len(depths)
    std = (sum((d - mean) ** 2 for d in depths) / len(depths)) ** 0.5
    assert 0.8 * sigma < std < 1.2 * sigma
    assert abs(rig.z - 5.0) < sigma


def test_leak_disabled_does_nothing():
    rig = dived()
    rig.set_param("FS_LEAK_ENABLE", 0)
    rig.set_param("SIM_LEAK", 1)
    rig.run(1.0)
    assert "Leak Detected" not in rig.texts() and rig.ap.snapshot()["mode"] == "GUIDED"


def test_leak_warn_only_warns_every_20_s_with_critical_status_and_keeps_the_mode():
    rig = dived()
    assert rig.ap.param_values()["FS_LEAK_ENABLE"] == 1       # ArduSub's default: warn only
    rig.set_param("SIM_LEAK", 1)
    rig.run(LEAK_WARN_PERIOD_S + 1.0)
    warnings = [m for m in rig.received("STATUSTEXT") if m.text == "Leak Detected"]
    assert len(warnings) == 2 and all(m.severity == mavlink2.MAV_SEVERITY_CRITICAL for m in warnings)
    assert rig.ap.snapshot()["mode"] == "GUIDED" and "leak" in rig.ap.snapshot()["failsafe"]
    assert heartbeat(rig).system_status == mavlink2.MAV_STATE_CRITICAL
    rig.set_param("SIM_LEAK", 0)
    rig.run(1.0)
    assert heartbeat(rig).system_status == mavlink2.MAV_STATE_ACTIVE


def test_leak_surface_surfaces_an_armed_vehicle():
    rig = dived(depth_m=5.0)
    rig.set_param("FS_LEAK_ENABLE", 2)
    rig.set_param("SIM_LEAK", 1)
    rig.run(0.5)
    assert rig.ap.snapshot()["mode"] == "SURFACE"
    assert "Leak Detected" in rig.texts()
    assert [e["action"] for e in rig.events_of("failsafe") if e["failsafe"] == "leak"] == ["surface"]
    rig.run_until(lambda r: r.z < 0.2, 60.0)
    assert rig.z < 0.2 and rig.ap.snapshot()["armed"]


def test_leak_surface_while_disarmed_only_warns_and_a_refused_surface_does_not_disarm():
    rig = FaultRig(autopilot_hz=100)
    rig.set_param("FS_LEAK_ENABLE", 2)
    rig.set_param("SIM_LEAK", 1)
    rig.run(0.5)
    assert "Leak Detected" in rig.texts() and rig.ap.snapshot()["mode"] == "MANUAL"
    wet = dived(depth_m=5.0, mode="MANUAL")        # SURFACE needs the depth sensor: refused, still armed
    wet.set_param("FS_LEAK_ENABLE", 2)
    wet.set_param("SIM_BARO_DISABLE", 1)
    wet.set_param("SIM_LEAK", 1)
    wet.run(0.5)
    assert "Leak Detected" in wet.texts() and wet.ap.snapshot()["armed"]
    assert "Mode change failed: SURFACE need alt estimate" in wet.texts()        # Sub::set_mode's words


def test_without_a_leak_detector_pin_no_leak_is_seen():
    rig = dived()
    rig.set_param("LEAK1_PIN", -1)
    rig.set_param("FS_LEAK_ENABLE", 2)
    rig.set_param("SIM_LEAK", 1)
    rig.run(1.0)
    assert "Leak Detected" not in rig.texts() and rig.ap.snapshot()["mode"] == "GUIDED"
