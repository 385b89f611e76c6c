"""Events and snapshot() as the interface contract gives them to the Zenoh plane."""

import json

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.firmware_rig import Rig

TYPES = {"mode", "arm", "disarm", "plan", "arrival", "refusal", "failsafe", "mission", "statustext"}
SNAPSHOT_KEYS = {"time_s", "depth_m", "velocity_mps", "accel_mps2", "thrust_n", "z_d_m", "v_d_mps", "a_d_mps2",
                 "s_mps", "mode", "armed", "target_depth_m", "energy_j", "battery_remaining_pct",
                 "battery_voltage_v", "failsafe"}


def test_every_event_has_the_contract_fields_and_matches_a_statustext_but_a_mode_change():
    """A mode change is told by an immediate HEARTBEAT, as ArduSub tells it (no text); every other event here has
    its STATUSTEXT, the planner's at DEBUG (uvsitl's own news, which ArduSub has not)."""
    rig = Rig()
    rig.run(1.0, gcs_heartbeat=True)
    rig.arm()
    rig.set_mode("GUIDED")
    assert rig.received("HEARTBEAT")[-1].custom_mode == 4   # sent with the change, before the next tick
    rig.goal_global(2.0)
    rig.goal_global(500.0)
    rig.run(10.0, gcs_heartbeat=True)                       # arrives (2 m is a 7.4 s plan)
    rig.run(7.0)                                            # no more heartbeats: GCS failsafe disarms
    kinds = {e["type"] for e in rig.events}
    assert {"mode", "arm", "plan", "arrival", "refusal", "failsafe", "disarm"} <= kinds <= TYPES
    texts = rig.texts()
    severities = {v.name.removeprefix("MAV_SEVERITY_") for v in mavlink2.enums["MAV_SEVERITY"].values()}
    for e in rig.events:
        assert isinstance(e["time_s"], float) and e["severity"] in severities
        assert (e["text"] not in texts) == (e["type"] == "mode") and len(e["text"]) <= 50
    assert {e["severity"] for e in rig.events_of("plan") + rig.events_of("arrival")} == {"DEBUG"}
    plan = next(e for e in rig.events_of("plan") if e["target_depth_m"] == 2.0)
    assert plan["plan"]["z_target_m"] == 2.0 and plan["energy_j"] > 0.0
    assert rig.events_of("failsafe")[0]["failsafe"] == "gcs"
    assert [e["time_s"] for e in rig.events] == sorted(e["time_s"] for e in rig.events)


def test_snapshot_has_the_contract_keys_in_si_units_and_is_json_ready():
    rig = Rig()
    rig.arm()
    rig.set_mode("GUIDED")
    rig.goal_global(3.0)
    rig.run(3.0)
    snap = rig.ap.snapshot()
    assert set(snap) == SNAPSHOT_KEYS
    assert snap["mode"] == "GUIDED" and snap["armed"] is True and snap["target_depth_m"] == 3.0
    assert 0.0 < snap["depth_m"] < 3.0 and snap["velocity_mps"] > 0.0 and snap["energy_j"] > 0.0
    assert abs(snap["depth_m"] - snap["z_d_m"]) < 0.01
    json.dumps(snap, allow_nan=False)
