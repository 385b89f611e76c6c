"""Parity with the real ArduSub: one ground-station dialogue (tests/support/parity_dialogue.py) run against ArduSub's SITL
binary and against `uvsitl run`, side by side, and compared row by row. Every row must be equal, or stand in
INTENDED_DIFFERENCES with its reason. The rows and both vehicles' details are written to a JSON file
($UVSITL_PARITY_JSON, else out/parity.json) that tests/support/parity_table.py turns into docs/sitl.md's table.

The binary is found through $ARDUSUB_BIN (the Makefile sets it to ../shared/ardupilot/ardusub when that exists);
without it the test is skipped, saying why. Both vehicles run at SPEEDUP: ArduSub's EKF takes about 41 simulated
seconds to use its GPS, and every rate and wait of the dialogue is in the vehicle's own simulated time.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from tests.support.ardupilot_rig import ardusub_binary, frame_defaults
from tests.support.parity_dialogue import HOME, compare, ardusub_link, open_rows, run_dialogue, uvsitl_link
from tests.support.parity_table import DEFAULT_JSON, DOC, DOC_JSON, with_section

pytestmark = [pytest.mark.sitl, pytest.mark.long]  # every test here starts `uvsitl run` or ArduSub, but the doc's check

JSON_ENV = "UVSITL_PARITY_JSON"
SPEEDUP = 5.0  # both vehicles; ArduSub's SITL keeps up at about 4.7x on two busy cores, lockstep either way

# Row name -> why uvsitl differs from ArduSub there on purpose, in the whole row. Everything else must match.
POSITION_AT_BOOT = ("uvsitl's position source is ready at boot (no GPS to acquire, no EKF to align), so GUIDED flies at "
                    "once; ArduSub's SITL GPS gives its EKF a position about 41 s after boot")
INTENDED_DIFFERENCES: dict[str, str] = {
    # ArduSub boots its sensors and EKF3 for seconds (CRITICAL until the EKF initialises, texts as each starts);
    # uvsitl's estimator has its first reading at its first tick and its position source is known from boot
    "heartbeat (first)": "ArduSub's first heartbeats come before its EKF initialises (CRITICAL); uvsitl's estimator "
                         "is ready at its first tick",
    "STATUSTEXT during sensor start-up (any step)": "ArduSub's barometers, GPS, AHRS and EKF3 announce their start; "
                                                    "uvsitl's sensors and estimator start at once and are no EKF3",
    "EKF_STATUS_REPORT flags (before a position fix)": POSITION_AT_BOOT,
    "REQUEST_MESSAGE HOME_POSITION (before a position fix)": POSITION_AT_BOOT,
    "REQUEST_MESSAGE GPS_GLOBAL_ORIGIN (before a position fix)": POSITION_AT_BOOT,
    "modes accepted by DO_SET_MODE (before a position fix)": POSITION_AT_BOOT,
    # uvsitl simulates one axis and flies it with its own controller: it has the parameters of that, not ArduSub's
    # 1400 (those QGC's pages read are checked row by row)
    "PARAM_REQUEST_LIST count": "uvsitl has the parameters of its depth axis and its own controller, not all of ArduSub's",
    "SMC_*/EET_* parameters": "the sliding-mode controller's and the EET planner's own parameters, which ArduSub has not",
    # stricter on purpose (docs/sitl.md): a value outside a parameter's range is refused with a warning
    "PARAM_SET out of range (FS_GCS_TIMEOUT 1000)": "uvsitl refuses an out-of-range PARAM_SET (warning, value kept); "
                                                    "ArduSub stores any value",
    # uvsitl reports ArduSub 4.5 and keeps 4.5's names, which 4.7 renamed (SR0_* to MAV1_*, SYSID_THISMAV to MAV_SYSID)
    "SR0_*/MAV1_* parameter names": "ArduSub 4.5's stream-rate names SR0_*, kept while uvsitl reports 4.5",
    "SYSID_THISMAV, SYSID_MYGCS / MAV_SYSID, MAV_GCS_SYSID": "ArduSub 4.5's names, kept while uvsitl reports 4.5",
    "AUTOPILOT_VERSION flight_sw_version": "uvsitl reports ArduSub 4.5.0; the binary is 4.7.0-dev",
    "REQUEST_MESSAGE 435 AVAILABLE_MODES": "AVAILABLE_MODES came with ArduPilot 4.6; uvsitl reports 4.5 and speaks its "
                                          "dialect (pymavlink's ardupilotmega has no AVAILABLE_MODES)",
    # the plants: each simulator has the parameters of its own physics and environment
    "VEH_*/SIM_* parameters": "the plant's and environment's parameters of each simulator (ArduPilot SITL's SIM_*, "
                              "uvsitl's VEH_* and SIM_*)",
    # the simulators' ground truth of their own plants: ArduPilot's SITL streams SIMSTATE (164), uvsitl SIM_STATE (108)
    "rate SIMSTATE": "ArduPilot SITL's ground truth of its own physics (ardupilotmega SIMSTATE)",
    "rate SIM_STATE": "uvsitl's ground truth of its plant (common SIM_STATE, docs/sitl.md 'Ground truth')",
    # what ArduSub streams of hardware and estimators uvsitl's vehicle has not
    "rate AHRS": "the DCM's own state (gyro drift, renormalisation): uvsitl's vehicle has no attitude to estimate",
    "rate GIMBAL_DEVICE_ATTITUDE_STATUS": "ArduSub's SITL drives a camera mount (sub.parm MNT1_TYPE); uvsitl's vehicle "
                                          "has none",
    "rate MEMINFO": "a flight controller's free memory: uvsitl runs on no flight controller",
    "rate POWER_STATUS": "a flight controller's supply rails: uvsitl runs on no flight controller",
    "rate SCALED_IMU3": "ArduPilot's SITL simulates three IMUs; uvsitl's board reports two (RAW_IMU, SCALED_IMU2)",
    "rate SCALED_PRESSURE3": "ArduSub sends its temperature sensor's reading there; uvsitl's vehicle has none",
    "rate TERRAIN_REPORT": "ArduSub's terrain database; uvsitl has none (its seafloor is its rangefinder's)",
    "rate VIBRATION": "the IMU's vibration from motors and hull; uvsitl's accelerometer has white noise, no vibration",
}
# Row (or row pattern) -> {item pattern -> why}: the items (list entries, dict keys) a row may differ in on purpose;
# the rest of the row must match. An item that no longer differs anywhere is stale and fails the test.
TEXT_OF_GUIDED = ("uvsitl says why it takes no depth goal from a GUIDED target ArduSub would not fly or would fly "
                  "elsewhere (its rule for bad input); ArduSub says nothing")
INTENDED_ITEMS: dict[str, dict[str, str]] = {
    "STATUSTEXT during before a position fix": {
        "WARNING: Flight mode change failed AUTO": POSITION_AT_BOOT + " (with it, AUTO is refused for want of a "
                                                   "mission, as ArduSub refuses it once it has one)",
    },
    "STATUSTEXT *": {
        "WARNING: Mode change failed: * requires position": POSITION_AT_BOOT,
        "INFO: waiting for a rangefinder reading": "ArduSub's SITL rangefinder (sub.parm's analog one) reads nothing "
                                                   "when SURFTRAK is entered; uvsitl's sonar is read when SURFTRAK flies "
                                                   "(armed)",
        "WARNING: FS_GCS_TIMEOUT: # outside #..#": "uvsitl refuses an out-of-range PARAM_SET, saying why",
        "WARNING: # more requests refused in the last second": "uvsitl tells at most 5 refusals a simulated second, "
                                                               "then their count, so a flood of bad requests cannot "
                                                               "drown the link; the dialogue's mode sweep is one",
        "WARNING: Guided: type_mask gives no position target": TEXT_OF_GUIDED,
        "WARNING: Guided: target # m away, only depth flown": TEXT_OF_GUIDED,
        "DEBUG: *": "uvsitl's own news, at DEBUG: its planner's plans, holds and arrivals, its SMC's saturation, the "
                    "link's bad frames (ArduSub has none of them)",
    },
    "NAMED_VALUE_FLOAT names": {
        "SMC_S": "the SMC's sliding variable s (m/s), uvsitl's own",
        "THRUST_N": "the SMC's thrust U (N), uvsitl's own",
        "ENERGY_J": "the energy drawn (J), uvsitl's own",
        "RX_DROP": "uvsitl's count of dropped received frames",
    },
    "common parameters' defaults": {
        "ARMING_CHECK": "ArduSub 4.5's default, 1 (every check), kept while uvsitl reports 4.5 (4.7 made it 448)",
        "RNGFND1_TYPE": "uvsitl's sonar is a Ping on BlueOS, a MAVLink rangefinder (10); sub.parm gives ArduSub's SITL "
                        "an analog one (1)",
    },
    "AUTOPILOT_VERSION capabilities": {
        "SET_ATTITUDE_TARGET": "uvsitl's vehicle has no attitude to target",
        "COMPASS_CALIBRATION": "uvsitl's vehicle has no compass",
        "MISSION_FENCE": "uvsitl keeps no geofence (its mission protocol refuses fence items)",
        "MISSION_RALLY": "uvsitl keeps no rally points (its mission protocol refuses them)",
    },
    "parameters ArduSub has not (beyond SMC_, EET_, SR0_, SYSID_, VEH_, SIM_)": {
        "FS_DEPTH_MAX": "uvsitl's deepest goal, its own failsafe",
        "THR_MAX": "the SMC's upper thrust bound (N), uvsitl's own",
        "THR_MIN": "the SMC's lower thrust bound (N), uvsitl's own",
        "RNGFND1_MAX_CM": "ArduSub 4.5's name, kept while uvsitl reports 4.5 (4.7: RNGFND1_MAX in m)",
        "RNGFND1_MIN_CM": "ArduSub 4.5's name, kept while uvsitl reports 4.5 (4.7: RNGFND1_MIN in m)",
    },
}


def dialogue_with(link):
    """The dialogue's record on the connection link (a vehicle context manager) yields."""
    with link as conn:
        return run_dialogue(conn, SPEEDUP, HOME)


def stale_intentions(rows: list[dict]) -> list[str]:
    """The intended differences a run did not need: rows that came out equal, items no row differed in. One run
    under load can miss a message either vehicle sends late, so they are checked on the run the docs keep."""
    stale = sorted(set(INTENDED_DIFFERENCES) - {r["name"] for r in rows if not r["equal"]})
    used = {item for r in rows for item in r["intended_items_used"]}
    stale_items = sorted(item for items in INTENDED_ITEMS.values() for item in items if item not in used)
    return [f"row {name}" for name in stale] + [f"item {item}" for item in stale_items]


def test_uvsitl_answers_a_ground_station_as_ardusub_does():
    binary = ardusub_binary()
    frame_defaults(binary, "vectored")
    with ThreadPoolExecutor(max_workers=2) as pool:
        ardusub = pool.submit(dialogue_with, ardusub_link(binary, SPEEDUP, HOME))
        uvsitl = pool.submit(dialogue_with, uvsitl_link(SPEEDUP, HOME))
        ardusub_record, uvsitl_record = ardusub.result(), uvsitl.result()
    rows = compare(ardusub_record, uvsitl_record, INTENDED_DIFFERENCES, INTENDED_ITEMS)
    out = Path(os.environ.get(JSON_ENV) or DEFAULT_JSON)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"version": 1, "speedup": SPEEDUP, "home": HOME, "ardusub_binary": str(binary),
                               "rows": rows,
                               "details": {"ardusub": ardusub_record.details, "uvsitl": uvsitl_record.details}},
                              indent=1, default=str) + "\n", encoding="utf-8")
    differing = open_rows(rows)
    assert not differing, f"{len(differing)} of {len(rows)} rows differ from ArduSub (see {out}):\n" + "\n".join(
        f"  {r['name']}: ArduSub {r['ardusub']!r} / uvsitl {r['uvsitl']!r}" for r in differing)


def test_the_docs_table_is_the_one_generated_from_the_recorded_run():
    """docs/sitl.md's parity section is tests/support/parity_table.py's for docs/parity.json (the parity test's run it
    keeps), and that run left no difference open and needed every intended one."""
    report = json.loads(DOC_JSON.read_text(encoding="utf-8"))
    doc = DOC.read_text(encoding="utf-8")
    assert with_section(doc, report) == doc, "run `python -m tests.support.parity_table --update out/parity.json`"
    assert not open_rows(report["rows"]) and len(report["rows"]) > 100
    stale = stale_intentions(report["rows"])
    assert not stale, f"intended differences the recorded run did not need (remove them, or record again): {stale}"
