"""The downward rangefinder and the ground truth, from the sonar model to what a ground station gets: DISTANCE_SENSOR
and RANGEFINDER against the configured seafloor and the true depth (SIM_STATE), no echo without a bottom, and
SIM_STATE against the vehicle's reported depth, at --speedup max, where compiled spans run between stream ticks."""

from __future__ import annotations

import math
import statistics

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from tests.support.ground_station import Gcs
from uvsitl.world.rangefinder import Rangefinder, RangefinderModel

BOTTOM_M = 20.0
# the SURFTRAK dives fly ideal thrusters: with the T200s on, no "Arrived at" came within 60 s (open: docs/sitl.md,
# Thrusters and environment, the ESC dead band's creep at hold)
IDEAL_THRUSTERS = ("--set", "thrusters.ideal=true")
LASER = M.MAV_SYS_STATUS_SENSOR_LASER_POSITION
FAST = ("--speedup", "max", "--set", "failsafe.gcs_enable=0")


def test_the_sonar_reads_the_distance_to_the_seafloor_and_no_echo_beyond_its_reach():
    sonar = Rangefinder(RangefinderModel(bottom_depth_m=BOTTOM_M, max_range_m=30.0))
    assert [sonar.range_m(0.0, z) for z in (0.0, 12.5, -1.0, BOTTOM_M + 1.0)] == [BOTTOM_M, 7.5, BOTTOM_M, 0.0]
    assert Rangefinder(RangefinderModel(bottom_depth_m=50.0, max_range_m=30.0)).range_m(0.0, 10.0) == math.inf
    assert Rangefinder(RangefinderModel()).range_m(0.0, 10.0) == math.inf   # no bottom


def test_the_sonar_noise_is_proportional_and_the_same_for_the_same_seed_and_time():
    noisy = Rangefinder(RangefinderModel(BOTTOM_M, 30.0, 0.01, seed=3))
    draws = [noisy.range_m(k / 400.0, 10.0) - 10.0 for k in range(2000)]
    assert statistics.pstdev(draws) == pytest.approx(0.1, rel=0.1)   # 1 % of 10 m
    assert Rangefinder(noisy.model).range_m(1.0, 10.0) == noisy.range_m(1.0, 10.0) != noisy.range_m(1.0025, 10.0)


def _dive_telemetry(gcs: Gcs, goal_m: float) -> list:
    """What the station receives from the goal until the vehicle reports the goal's depth (within 0.1 m)."""
    gcs.dive(goal_m, patient=False)
    messages: list = []

    def keep(msg) -> bool:
        messages.append(msg)
        return msg.get_type() == "GLOBAL_POSITION_INT" and msg.relative_alt < -(goal_m - 0.1) * 1000.0

    gcs.wait(["GLOBAL_POSITION_INT", "DISTANCE_SENSOR", "RANGEFINDER", "ATTITUDE", "AHRS2", "VFR_HUD", "SIM_STATE",
              "SYS_STATUS"], keep, 60.0)
    return messages


def _by_time(messages: list, kind: str) -> dict:
    return {m.time_boot_ms: m for m in messages if m.get_type() == kind}


@pytest.mark.parametrize("sensors, depth_tol_m, speed_tol_mps", [
    (["--set", "sensors.ideal=true"], 1e-3, 1e-3),   # the estimate is the truth: the same tick's must match
    ([], 0.01, 0.02),   # the default, realistic sensors: within their noise (measured 3 mm, 4 mm/s at most)
])
def test_during_a_dive_the_rangefinder_and_sim_state_follow_the_true_depth_at_every_stream_tick(fleet_running, 
        sensors, depth_tol_m, speed_tol_mps):
    """With the ideal sensors the vehicle's depth estimate is exact, so GLOBAL_POSITION_INT (for the sonar) and
    AHRS2 and VFR_HUD (for SIM_STATE) of the same tick are the truth: a range or SIM_STATE left over from an
    earlier tick (before a compiled span) would miss it by the distance travelled since, cm at 1 m/s. With the
    realistic ones they agree within the estimate's noise."""
    with fleet_running(*FAST, "--set", f"environment.bottom_depth={BOTTOM_M}", *sensors) as sitl, Gcs(sitl) as gcs:
        messages = _dive_telemetry(gcs, 12.0)
    position = _by_time(messages, "GLOBAL_POSITION_INT")
    sonar = [m for m in messages if m.get_type() == "DISTANCE_SENSOR"]
    paired = [(d, position[d.time_boot_ms]) for d in sonar if d.time_boot_ms in position]
    moving = [(d, p) for d, p in paired if p.vz > 30]   # cm/s: descending
    assert len(moving) >= 5, len(moving)
    for d, p in paired:
        assert (d.min_distance, d.max_distance, d.orientation) == (50, 3000, M.MAV_SENSOR_ROTATION_PITCH_270)
        assert d.current_distance == pytest.approx((BOTTOM_M + p.relative_alt / 1000.0) * 100.0,
                                                   abs=1.0 + depth_tol_m * 100.0)
        assert d.signal_quality == 0   # the MAVLink backend's companion sends none: unknown
    ranges = [m for m in messages if m.get_type() in ("RANGEFINDER", "DISTANCE_SENSOR")]
    for r, d in zip(ranges, ranges[1:]):   # RANGEFINDER comes just before the DISTANCE_SENSOR of its tick
        if r.get_type() == "RANGEFINDER" and d.get_type() == "DISTANCE_SENSOR":
            assert r.distance * 100.0 == pytest.approx(d.current_distance, abs=0.5) and r.voltage == 0.0

    truth, tick = [], {}   # SIM_STATE with the AHRS2 (altitude) and VFR_HUD (climb) of its tick, sent just before it
    for m in messages:
        if m.get_type() in ("AHRS2", "VFR_HUD"):
            tick[m.get_type()] = m
        elif m.get_type() == "SIM_STATE":
            if len(tick) == 2:
                truth.append((m, tick["AHRS2"], tick["VFR_HUD"]))
            tick = {}
    assert sum(1 for s, _, _ in truth if s.vd > 0.3) >= 5, len(truth)
    for s, ahrs2, hud in truth:
        assert -s.alt == pytest.approx(-ahrs2.altitude, abs=depth_tol_m)
        assert s.vd == pytest.approx(-hud.climb, abs=speed_tol_mps)
    assert len([m for m in messages if m.get_type() == "SIM_STATE"]) >= 0.9 * len(_by_time(messages, "ATTITUDE"))
    _assert_zacc_is_the_true_acceleration_less_gravity(messages)
    status = [m for m in messages if m.get_type() == "SYS_STATUS"][-1]
    assert status.onboard_control_sensors_present & status.onboard_control_sensors_enabled & \
        status.onboard_control_sensors_health & LASER


def _assert_zacc_is_the_true_acceleration_less_gravity(messages: list) -> None:
    """SIM_STATE's zacc (specific force, down) plus g is the rate of its vd: between two SIM_STATEs (dated by
    the ATTITUDE before each) the mean of the two accelerations matches the change of vd over the time, bar
    the few intervals across a thrust switch of the plan."""
    dated, when = [], None
    for m in messages:
        if m.get_type() == "ATTITUDE":
            when = m.time_boot_ms / 1000.0
        elif m.get_type() == "SIM_STATE" and when is not None:
            dated.append((when, m))
    errors = [abs((b.vd - a.vd) / (tb - ta) - (0.5 * (a.zacc + b.zacc) + 9.80665))
              for (ta, a), (tb, b) in zip(dated, dated[1:]) if tb > ta]
    assert len(errors) >= 10 and statistics.median(errors) < 0.01, errors
    assert max(abs(m.zacc + 9.80665) for _, m in dated) > 0.1   # the dive accelerates: not a constant -g


def test_with_no_seafloor_the_rangefinder_reads_out_of_range_and_stays_healthy(fleet_running):
    """No echo reads one cm past the maximum; the sensor still has data (healthy)."""
    with fleet_running("--set", "failsafe.gcs_enable=0") as sitl, Gcs(sitl) as gcs:
        d = gcs.wait("DISTANCE_SENSOR")
        r = gcs.wait("RANGEFINDER")
        status = gcs.wait("SYS_STATUS")
    assert (d.current_distance, d.max_distance, d.signal_quality) == (3001, 3000, 0)
    assert r.distance == pytest.approx(30.01)
    assert status.onboard_control_sensors_health & LASER


def test_without_a_rangefinder_nothing_is_streamed_and_sys_status_shows_none(fleet_running):
    with fleet_running("--set", "rangefinder.fitted=false") as sitl, Gcs(sitl) as gcs:
        assert gcs.set_param("RNGFND1_TYPE", 0) == 0   # the configured default, echoed
        assert gcs.set_param("RNGFND1_TYPE", 1) == 0   # an analog one: not modelled, refused
        assert gcs.wait_text(lambda t: t.startswith("RNGFND1_TYPE")) == "RNGFND1_TYPE: 1 not modelled, only 0, 10"
        messages = gcs.collect(1.0, ["DISTANCE_SENSOR", "RANGEFINDER", "SYS_STATUS"])
        assert gcs.set_param("RNGFND1_TYPE", 10) == 10   # fitted at run time: the sonar is there
        gcs.wait("DISTANCE_SENSOR")
    assert [m.get_type() for m in messages if m.get_type() != "SYS_STATUS"] == []
    assert not any(m.onboard_control_sensors_present & LASER for m in messages if m.get_type() == "SYS_STATUS")


SURFTRAK = 21


def test_surftrak_holds_the_range_it_had_and_the_pilot_moves_the_target(fleet_running):
    """mode_surftrak.cpp: the range at entry becomes the target; a climb by the pilot raises it by the depth
    climbed; the vehicle then holds that distance above the seafloor (truth: SIM_STATE)."""
    with fleet_running("--speedup", "10", "--set", f"environment.bottom_depth={BOTTOM_M}", *IDEAL_THRUSTERS) as sitl, \
            Gcs(sitl) as gcs:
        assert _surftrak_at(gcs, 12.0) == 8.0   # "rangefinder target is 8.00 meters"
        assert gcs.wait("NAMED_VALUE_FLOAT", lambda m: m.name == "RFTarget").value == pytest.approx(8.0, abs=0.01)
        gcs.texts.clear()
        climb, depth_m = M.MAVLink_manual_control_message(gcs.target, 0, 0, 1000, 0, 0), 12.0
        while depth_m > 10.5:   # full climb, the stick resent well within FS_PILOT_TIMEOUT, let go on a fresh depth
            gcs.send(climb)
            depth_m = -gcs.latest("SIM_STATE").alt
        neutral = M.MAVLink_manual_control_message(gcs.target, 0, 0, 500, 0, 0)
        gcs.send(neutral)
        text = gcs.wait_text(lambda text: text.startswith("rangefinder target"), 30.0)
        target_m = gcs.wait("NAMED_VALUE_FLOAT", lambda m: m.name == "RFTarget" and m.value > 9.0).value  # unrounded
        assert 9.5 < target_m < 10.5 and text == f"rangefinder target is {target_m:.2f} meters"  # 8 m + ~2 climbed
        for k in range(100):   # 10 s of SIM_STATE at 10 Hz: the filtered range catches up, the goal settles
            gcs.wait("SIM_STATE")
            if not k % 5:      # the stick kept at neutral, as a joystick streams it (its loss would disarm)
                gcs.send(neutral)
        later = []
        for _ in range(5):
            gcs.send(neutral)
            later += gcs.collect(0.1, ["SIM_STATE", "DISTANCE_SENSOR"])
    # within RANGE_SETTLE_M, what the filtered range's catching up after the climb may leave, and the tracking
    assert all(abs(BOTTOM_M + m.alt - target_m) < 0.015 for m in later if m.get_type() == "SIM_STATE"), str(\
        [round(BOTTOM_M + m.alt - target_m, 4) for m in later if m.get_type() == "SIM_STATE"])
    assert all(abs(m.current_distance / 100.0 - target_m) <= 0.015 for m in later if m.get_type() == "DISTANCE_SENSOR")


@pytest.mark.parametrize("bottom, says", [
    (["--set", f"environment.bottom_depth={BOTTOM_M}"], "descend below -0.500000 meters to hold range"),  # shallow
    ([], "waiting for a rangefinder reading"),   # the default: no seafloor, no echo
])
def test_surftrak_says_why_it_cannot_hold_range_yet_and_holds_depth(fleet_running, bottom, says):
    with fleet_running(*bottom) as sitl, Gcs(sitl) as gcs:
        gcs.patient()
        gcs.arm()
        gcs.set_mode(SURFTRAK)
        assert gcs.wait_text(lambda text: text in (says, "waiting for a rangefinder reading")) == says
        status = gcs.wait("SYS_STATUS")
        target = gcs.wait("NAMED_VALUE_FLOAT", lambda m: m.name == "RFTarget")
    assert status.onboard_control_sensors_enabled & M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    assert target.value == pytest.approx(-0.01)   # ArduSub's INVALID_TARGET, in m


def _surftrak_at(gcs: Gcs, depth_m: float) -> float:
    """Dive in GUIDED to depth_m, let the filtered range settle, switch to SURFTRAK and return the range target
    it announces (m, to the cm it says)."""
    gcs.dive(depth_m)
    gcs.wait_text(lambda text: text.startswith(f"Arrived at {int(depth_m)}"), 60.0)
    for _ in range(30):   # 3 s of SIM_STATE at 10 Hz: the filtered range settles (tau 0.64 s)
        gcs.wait("SIM_STATE")
    gcs.set_mode(SURFTRAK)
    for _ in range(10):   # 1 s of SIM_STATE: the mode's entry (a re-plan from the GUIDED reference to where the
        gcs.wait("SIM_STATE")   # vehicle is, 0.2 s) ends; the heartbeat tells the mode at once, not at 1 Hz
    return float(gcs.wait_text(lambda text: text.startswith("rangefinder target")).split()[3])


def test_surftrak_over_a_noisy_sonar_holds_the_range_without_replanning_or_chatter(running):
    """1 % noise at 8 m is 8 cm a reading; SURFTRAK follows the range low-passed at RANGEFINDER_WPNAV_FILT_HZ
    (3.5 mm left), so its goal stays within RANGE_MOVE_M: no plan, no STATUSTEXT over 10 s of holding (before
    the filter, 641 plans, each announced and restarting the SMC integral), and the true distance held."""
    noisy = ("--set", "rangefinder.noise=0.01", "--set", "rangefinder.seed=7")
    with running("--speedup", "10", "--set", f"environment.bottom_depth={BOTTOM_M}", *noisy,
                 *IDEAL_THRUSTERS) as sitl, \
            Gcs(sitl) as gcs:
        target_m = _surftrak_at(gcs, 12.0)
        gcs.texts.clear()
        start = gcs.wait("SIM_STATE")
        held = gcs.collect(1.0, ["SIM_STATE", "STATUSTEXT", "GLOBAL_POSITION_INT"])
    span_ms = [m.time_boot_ms for m in held if m.get_type() == "GLOBAL_POSITION_INT"]
    assert span_ms[-1] - span_ms[0] >= 8000   # ~10 s of simulated holding at --speedup 10
    assert target_m == pytest.approx(8.0, abs=0.05)   # the filtered range, not one noisy reading
    assert [m.text for m in held if m.get_type() == "STATUSTEXT"] == []
    assert all(abs(BOTTOM_M + m.alt - target_m) < 0.02 for m in [start, *held] if m.get_type() == "SIM_STATE")


def test_surftrak_refuses_a_target_shallower_than_surftrak_depth_and_resets(fleet_running):
    """mode_surftrak.cpp set_rangefinder_target_cm: with SURFTRAK_DEPTH at 2 m, the pilot climbs from 3 m to
    above it and lets go: no target there ("descend below ...", cut to STATUSTEXT's 50 characters), RFTarget
    back to ArduSub's invalid -0.01 m, and none taken while the vehicle holds there."""
    with fleet_running("--speedup", "10", "--set", "environment.bottom_depth=5.0", *IDEAL_THRUSTERS) as sitl, \
            Gcs(sitl) as gcs:
        assert gcs.set_param("SURFTRAK_DEPTH", -200) == -200
        assert gcs.set_param("PILOT_SPEED_UP", 30) == 30   # a slow climb: the stick is let go near 1.6 m, not late
        assert _surftrak_at(gcs, 3.0) == pytest.approx(2.0, abs=0.01)
        gcs.texts.clear()
        climb = M.MAVLink_manual_control_message(gcs.target, 0, 0, 1000, 0, 0)
        while gcs.wait("SIM_STATE").alt < -1.6:   # full climb, resent well within FS_PILOT_TIMEOUT
            gcs.send(climb)
        gcs.send(M.MAVLink_manual_control_message(gcs.target, 0, 0, 500, 0, 0))
        says = gcs.wait_text(lambda text: "rangefinder" in text, 30.0)
        gcs.wait("NAMED_VALUE_FLOAT", lambda m: m.name == "RFTarget" and m.value == pytest.approx(-0.01), 10.0)
        gcs.texts.clear()
        after = gcs.collect(0.3, ["SIM_STATE", "NAMED_VALUE_FLOAT"])
    assert says == "descend below -2.000000 meters to set rangefinder "
    assert all(0.5 < -m.alt < 2.0 for m in after if m.get_type() == "SIM_STATE")
    assert all(m.value == pytest.approx(-0.01) for m in after if m.get_type() == "NAMED_VALUE_FLOAT"
               and m.name == "RFTarget") and not any("rangefinder target" in t for t in gcs.texts)
