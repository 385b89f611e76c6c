"""ArduSub's depth controller as the firmware's (FirmwareConfig.psc, controller.kind ardusub): GUIDED's goal flown as
the offline emulation flies it, ALT_HOLD's stick rate within the pilot's limits and held where it stops, AUTO's
items, its parameters flown when set; the SMC's vehicle keeps ArduSub's tuning names stored, not flown."""

from dataclasses import replace

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.control import ardusub_psc as psc
from firmware_sim.flight.depth_control import PscTracking, SmcTracking
from firmware_sim.flight.pilot import pilot_climb_rate_mps
from firmware_sim.vehicle.config import FirmwareConfig
from tests.firmware.flight.test_ardusub_modes import stick
from tests.firmware.flight.test_auto import WP, upload
from tests.support.firmware_rig import Rig
from uvsitl.world.plant import integrate

ARDUSUB = replace(FirmwareConfig(), psc=psc.PscParams())
HZ = 400   # ArduSub's loop rate, the SITL's autopilot_hz


def guided(rig: Rig, depth_m: float, seconds: float) -> None:
    rig.set_mode("GUIDED")
    rig.arm()
    rig.goal_global(depth_m)
    rig.run(seconds)


@pytest.mark.parametrize("ticks_between", [0, 1])
def test_a_goal_sent_with_alt_hold_is_flown_whether_or_not_a_tick_came_between(ticks_between):
    """A station that sets ALT_HOLD and sends a depth target at once: the goal is flown, not taken for the mode's
    own hold (a climb rate of 0 where it began)."""
    rig = Rig(config=ARDUSUB, autopilot_hz=HZ)
    rig.arm()
    rig.run(0.5)
    rig.set_mode("ALT_HOLD")
    for _ in range(ticks_between):
        rig.step()
    rig.goal_global(3.0)
    rig.run(20.0)
    assert abs(rig.z - 3.0) < 0.05


def test_the_smc_stays_the_default_and_its_tuning_page_is_stored_not_flown():
    rig = Rig()
    assert isinstance(rig.ap.depth_control, SmcTracking)
    assert "PSC_JERK_Z" not in rig.ap.param_values() and rig.ap.param_values()["PSC_ACCZ_P"] == 2.0   # sub.parm's


def test_a_guided_goal_is_flown_as_the_offline_emulation_flies_it():
    """The firmware's controller on its estimate of an ideal plant arrives where ardusub_psc's kernels on the truth
    do (fly_psc's loop, simulate_psc), within a few loops, and holds the goal; its shaped path is the reference the
    telemetry reports; holding it, its quiet ticks may fly as a compiled span, as the SMC's do."""
    rig, smc = Rig(ARDUSUB, autopilot_hz=HZ), Rig(autopilot_hz=HZ)
    assert isinstance(rig.ap.depth_control, PscTracking)
    for vehicle in (rig, smc):
        guided(vehicle, 6.0, 25.0)
        vehicle.ap.streaming = False      # no stream deadline ends a window
    window = rig.ap.quiet_window(rig.t)
    assert window is not None and window.psc is rig.ap.depth_control.q and window.table is None   # no SMC's plan
    smc_window = smc.ap.quiet_window(smc.t)
    assert smc_window.psc is None and smc_window.table is smc.ap.guidance.plan.table   # the SMC's plan, no PSC row
    t, z = np.array(rig.trace)[:, 0], np.array(rig.trace)[:, 1]
    q = psc.PscParams().row()
    x = psc.new_state(q)
    psc.engage(psc.GUIDED_LIMITS, 0.0, 0.0, 0.0, q, x)
    psc.set_depth_goal(6.0, x)
    zk = vk = ak = 0.0
    offline, plant_state = [], rig.plant.start_state()
    for k in range(len(t)):
        u = psc.guided_step(zk, vk, ak, 1.0 / HZ, ARDUSUB.thrust.max_n, ARDUSUB.thrust.min_n, q, x)
        offline.append(zk)
        zk, vk, ak = integrate(k / HZ, zk, vk, u, 1.0 / HZ, 1, rig.plant.row, plant_state)
    reach = t[np.argmax(z >= 5.9)] - t[np.argmax(np.array(offline) >= 5.9)]
    assert abs(reach) < 0.05
    assert abs(rig.z - 6.0) < 0.01 and rig.ap.snapshot()["z_d_m"] == pytest.approx(6.0, abs=0.01)


def test_alt_hold_flies_the_pilots_rate_within_its_limits_and_holds_where_it_stops():
    rig = Rig(ARDUSUB, autopilot_hz=HZ)
    guided(rig, 2.0, 20.0)
    assert abs(rig.z - 2.0) < 0.02
    assert rig.set_mode("ALT_HOLD") == mavlink2.MAV_RESULT_ACCEPTED
    p = rig.ap.params.values
    asked = pilot_climb_rate_mps(0, p, rig.ap.vehicle, rig.ap.thrust)
    stick(rig, 0, 6.0)                                          # full down
    assert rig.v == pytest.approx(asked, rel=0.05)
    stick(rig, 500, 2.0)              # let go: the shaped rate stops (at PILOT_ACCEL_Z), then is held as a goal
    goal = rig.ap.guidance.target_depth_m
    assert rig.ap.guidance.pilot is None and goal > 2.0 + 0.9 * 6.0 * asked
    stick(rig, 500, 20.0)             # the vehicle's overshoot of the stop rings out (ArduSub's default gains)
    held = len(rig.trace)
    stick(rig, 500, 5.0)
    assert max(abs(z - goal) for _, z, _, _ in rig.trace[held:]) < 0.02 and rig.ap.guidance.target_depth_m == goal
    assert rig.set_param("PILOT_ACCEL_Z", 200)[0].param_value == 200
    assert rig.ap.depth_control.x[psc.STATE.accel_max] == pytest.approx(2.0)   # ALT_HOLD's limits from PILOT_*


def test_auto_flies_its_items_through_the_depth_controller():
    rig = Rig(ARDUSUB, autopilot_hz=HZ)
    assert upload(rig, [(WP, -3.0, 2.0), (WP, -1.0, 0.0)]) == mavlink2.MAV_MISSION_ACCEPTED
    rig.arm()
    assert rig.ack(mavlink2.MAV_CMD_MISSION_START) == mavlink2.MAV_RESULT_ACCEPTED
    assert rig.run_until(lambda r: len(r.received("MISSION_ITEM_REACHED")) >= 2, timeout_s=90.0)
    assert [e["target_depth_m"] for e in rig.events_of("plan") if e["source"] == "mission"] == [3.0, 1.0]
    assert max(z for _, z, _, _ in rig.trace) > 2.9 and abs(rig.z - 1.0) < 0.1


def test_its_parameters_are_flown_when_set_and_held_to_their_limits():
    rig = Rig(ARDUSUB, autopilot_hz=HZ)
    q = rig.ap.depth_control.q
    assert rig.set_param("PSC_VELZ_IMAX", 500.0)[0].param_value == 500.0
    assert q[psc.PSC.velz + psc.PID.imax] == pytest.approx(5.0)             # cm/s^2 to the kernels' m/s^2
    assert rig.set_param("PSC_POSZ_P", 2.0)[0].param_value == 2.0 and q[psc.PSC.posz_p] == 2.0
    echo = rig.set_param("MOT_THST_HOVER", 0.9)[0]
    assert echo.param_value == 0.5 and q[psc.PSC.thst_hover] == 0.5
    assert any(text.startswith("MOT_THST_HOVER: 0.9 outside") for text in rig.texts())
