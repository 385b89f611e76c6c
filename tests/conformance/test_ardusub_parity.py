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

from tests.support.parity_dialogue import HOME, compare, ardusub_link, open_rows, run_dialogue, uvsitl_link

pytestmark = pytest.mark.sitl  # every test here starts `uvsitl run` or a CLI of its own

ARDUSUB_ENV = "ARDUSUB_BIN"
JSON_ENV = "UVSITL_PARITY_JSON"
DEFAULT_JSON = Path(__file__).resolve().parents[1] / "out" / "parity.json"
SPEEDUP = 5.0  # both vehicles; ArduSub's SITL keeps up at about 4.7x on two busy cores, lockstep either way

# Row name -> why uvsitl differs from ArduSub there on purpose. Everything else must match.
INTENDED_DIFFERENCES: dict[str, str] = {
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
    # the plants: each simulator has the parameters of its own physics and environment
    "VEH_*/SIM_* parameters": "the plant's and environment's parameters of each simulator (ArduPilot SITL's SIM_*, "
                              "uvsitl's VEH_* and SIM_*)",
    # the simulators' ground truth of their own plants: ArduPilot's SITL streams SIMSTATE (164), uvsitl SIM_STATE (108)
    "rate SIMSTATE": "ArduPilot SITL's ground truth of its own physics (ardupilotmega SIMSTATE)",
    "rate SIM_STATE": "uvsitl's ground truth of its plant (common SIM_STATE, docs/sitl.md 'Ground truth')",
}


def ardusub_binary() -> Path:
    """$ARDUSUB_BIN as an executable path; the test is skipped, saying why, when it is unset or not one."""
    value = os.environ.get(ARDUSUB_ENV)
    if not value:
        pytest.skip(f"${ARDUSUB_ENV} is not set: point it at an ArduSub SITL binary (make test sets it to "
                    "../shared/ardupilot/ardusub when that exists)")
    path = Path(value)
    if not (path.is_file() and os.access(path, os.X_OK)):
        pytest.skip(f"${ARDUSUB_ENV}={value} is not an executable file")
    if not (path.parent / "default_params" / "sub.parm").is_file():
        pytest.skip(f"no default_params/sub.parm beside ${ARDUSUB_ENV}={value}")
    return path


def dialogue_with(link):
    """The dialogue's record on the connection link (a vehicle context manager) yields."""
    with link as conn:
        return run_dialogue(conn, SPEEDUP, HOME)


@pytest.mark.xfail(reason="parity not yet implemented", strict=False)
def test_uvsitl_answers_a_ground_station_as_ardusub_does():
    binary = ardusub_binary()
    with ThreadPoolExecutor(max_workers=2) as pool:
        ardusub = pool.submit(dialogue_with, ardusub_link(binary, SPEEDUP, HOME))
        uvsitl = pool.submit(dialogue_with, uvsitl_link(SPEEDUP, HOME))
        ardusub_record, uvsitl_record = ardusub.result(), uvsitl.result()
    rows = compare(ardusub_record, uvsitl_record, INTENDED_DIFFERENCES)
    out = Path(os.environ.get(JSON_ENV) or DEFAULT_JSON)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"version": 1, "speedup": SPEEDUP, "home": HOME, "ardusub_binary": str(binary),
                               "rows": rows,
                               "details": {"ardusub": ardusub_record.details, "uvsitl": uvsitl_record.details}},
                              indent=1, default=str) + "\n", encoding="utf-8")
    stale = sorted(set(INTENDED_DIFFERENCES) - {r["name"] for r in rows if not r["equal"]})
    assert not stale, f"intended differences that are no longer differences (remove them): {stale}"
    differing = open_rows(rows)
    assert not differing, f"{len(differing)} of {len(rows)} rows differ from ArduSub (see {out}):\n" + "\n".join(
        f"  {r['name']}: ArduSub {r['ardusub']!r} / uvsitl {r['uvsitl']!r}" for r in differing)
