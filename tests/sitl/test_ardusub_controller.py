"""`uvsitl run` with ArduSub's depth controller (controller.kind ardusub) over MAVLink: a GUIDED dive flown as
`uvsitl simulate --controller ardusub` flies it, ALT_HOLD holding, its PSC_* parameters read and set as ArduSub's,
a bad one refused. Judged on the plant's truth (SIM_STATE, dated by the ATTITUDE it comes with)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from tests.support.dive_rig import record_truth
from tests.support.ground_station import ALT_HOLD, Gcs, mavlink2

pytestmark = pytest.mark.sitl

ARDUSUB = ("--set", "controller.kind=ardusub", "--set", "failsafe.gcs_enable=0")
# the plant and sensors simulate flies: the commanded thrust exactly, the exact pressure and the true rate
AS_SIMULATE = ("--set", "thrusters.ideal=true", "--set", "sensors.ideal=true")
GOAL_M, DIVE_S = 12.0, 40.0
DEPARTED_M = 0.2     # a dive's clock starts where it passes this depth (m): the same instant in both records
TRUTH_HZ = 100.0     # ATTITUDE, and the SIM_STATE sent with it (simulated Hz)


def crossing_s(times: np.ndarray, depths: np.ndarray, depth_m: float) -> float:
    """When (s) depths first reach depth_m (m), between samples linearly."""
    i = int(np.argmax(depths >= depth_m))
    assert i > 0 and depths[i] >= depth_m, f"never reached {depth_m} m"
    return float(times[i - 1] + (depth_m - depths[i - 1]) / (depths[i] - depths[i - 1]) * (times[i] - times[i - 1]))


def simulated(uvsitl, tmp_path) -> tuple[np.ndarray, np.ndarray]:
    """(t s, z m) of `uvsitl simulate --controller ardusub` diving to GOAL_M for DIVE_S."""
    path = tmp_path / "dive.csv"
    out = uvsitl("simulate", "--controller", "ardusub", "--target", str(GOAL_M), "--duration", str(DIVE_S),
                 "--out", str(path))
    assert out.returncode == 0, out.stderr
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return np.array([float(r["t"]) for r in rows]), np.array([float(r["z"]) for r in rows])


def test_a_guided_dive_flies_as_simulate_flies_it_and_holds(running, uvsitl, tmp_path):
    """From where each passes DEPARTED_M: the SITL's truth reaches the goal within a few ticks of simulate's,
    stays within 2 cm of simulate's depth along the whole dive, and holds the goal within a centimetre."""
    sim_t, sim_z = simulated(uvsitl, tmp_path)
    with running(*ARDUSUB, *AS_SIMULATE) as sitl, Gcs(sitl) as gcs:
        gcs.stream(mavlink2.MAVLINK_MSG_ID_ATTITUDE, TRUTH_HZ)
        gcs.dive(GOAL_M, patient=False)
        t0 = gcs.wait("ATTITUDE").time_boot_ms / 1000.0
        times, depths = record_truth(gcs, t0 + DIVE_S, 120.0)
    times, depths = times[times >= t0], depths[times >= t0]
    depths_start, sim_start = crossing_s(times, depths, DEPARTED_M), crossing_s(sim_t, sim_z, DEPARTED_M)
    arrival, sim_arrival = crossing_s(times, depths, GOAL_M) - depths_start, crossing_s(sim_t, sim_z, GOAL_M) - sim_start
    assert arrival == pytest.approx(sim_arrival, abs=0.02), (arrival, sim_arrival)   # 8 ticks of 400 Hz
    along = times - depths_start + sim_start
    dive = along <= sim_t[-1]
    assert np.max(np.abs(depths[dive] - np.interp(along[dive], sim_t, sim_z))) < 0.02
    hold = along >= DIVE_S - 10.0
    assert hold.sum() > 100 and np.sqrt(np.mean((depths[hold] - GOAL_M) ** 2)) < 0.01


def test_alt_hold_holds_the_depth_it_is_entered_at(running):
    """On the SITL's own T200s and noisy sensors: GUIDED to 4 m, settled there (at ArduSub's default gains the
    T200s' spin-up rings its overshoot out over some 45 s: 17 cm peak to peak at 20-30 s, under 4 cm from 45 s on),
    then ALT_HOLD holds where it was entered within a few centimetres."""
    with running(*ARDUSUB) as sitl, Gcs(sitl) as gcs:
        gcs.dive(4.0, patient=False)
        record_truth(gcs, gcs.wait("ATTITUDE").time_boot_ms / 1000.0 + 60.0, 60.0)
        gcs.set_mode(ALT_HOLD)
        t0 = gcs.wait("ATTITUDE").time_boot_ms / 1000.0
        entered_m = gcs.depth_m()
        times, depths = record_truth(gcs, t0 + 20.0, 60.0)
    held = depths[times >= t0]
    assert held.size > 50
    assert np.max(np.abs(held - entered_m)) < 0.05 and np.ptp(held) < 0.05


def test_its_parameters_are_ardusubs_and_a_bad_value_is_refused(fleet_running):
    """PSC_*, MOT_THST_HOVER and the WPNAV_* limits at ArduSub's defaults (the psc section's) in the list; a
    PARAM_SET takes, one outside the limits is refused in one STATUSTEXT and changes nothing. On a fleet's
    vehicle: the fleet flies ArduSub's controller as `uvsitl run` does."""
    with fleet_running(*ARDUSUB) as sitl, Gcs(sitl) as gcs:
        gcs.send(mavlink2.MAVLink_param_request_list_message(gcs.target, 1))
        listed = {}
        first = gcs.wait("PARAM_VALUE")
        listed[first.param_id] = first.param_value
        while len(listed) < first.param_count:
            msg = gcs.wait("PARAM_VALUE")
            listed[msg.param_id] = msg.param_value
        expected = {"PSC_POSZ_P": 3.0, "PSC_JERK_Z": 50.0, "MOT_THST_HOVER": 0.5, "PSC_VELZ_P": 8.0,
                    "PSC_VELZ_IMAX": 1000.0, "PSC_ACCZ_P": 0.5, "PSC_ACCZ_I": 0.1, "PSC_ACCZ_IMAX": 100.0,
                    "PSC_ACCZ_FLTE": 20.0, "WPNAV_SPEED_DN": 150.0, "WPNAV_SPEED_UP": 250.0, "WPNAV_ACCEL_Z": 100.0}
        assert {name: pytest.approx(listed[name]) for name in expected} == expected
        assert gcs.set_param("PSC_ACCZ_P", 0.75) == pytest.approx(0.75)
        assert gcs.set_param("PSC_ACCZ_P", -1.0) == pytest.approx(0.75)
        refusal = gcs.wait_text(lambda text: "PSC_ACCZ_P" in text)
        assert "outside" in refusal and "\n" not in refusal
        assert gcs.read_param("PSC_ACCZ_P") == pytest.approx(0.75)
