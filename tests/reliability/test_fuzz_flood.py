"""Bad input: tens of thousands of hostile datagrams while a dive runs at speedup 5, on the real process.

The vehicle never dies, the dive arrives as planned (as it does without the fuzz), a real ground station
is still answered, nothing the fuzz sent changes the vehicle's state, and what was dropped is counted by
reason where a ground station reads it (NAMED_VALUE_FLOAT RX_DROP, a DEBUG STATUSTEXT) and in the exit summary;
the fuzz's well-formed frames that the firmware refuses (NaN goals, unknown modes) were read and answered, so they
are counted as no drop.
"""

import random

from firmware_sim.control.planner import plan
from tests.support.ground_station import GUIDED, Gcs
from tests.support.ground_station import mavlink2 as M
from tests.support.reliability_rig import Flood, exit_drops, fly, hostile_datagrams, udp_address
from uvsitl.links import rx_drops

DEPTH_M = 8.0
MOVED_M = 0.005  # m from the surface: the dive has departed (as reliability_rig.fly times it)


def test_fuzz_during_a_dive_changes_nothing_and_is_counted_by_reason(fleet_running, config):
    planned_s = plan(0.0, 0.0, DEPTH_M, config.vehicle(), config.thrust(), config.planner()).t_end
    # the ideal sensors and thrusters fly the plan's duration to well within 1 s, so a slower dive is the fuzz's
    with fleet_running("--set", "sensors.ideal=true", "--set", "thrusters.ideal=true", speedup=5) as sitl, \
            Gcs(sitl) as gcs:
        lam = gcs.read_param("SMC_LAMBDA")
        flood = Flood(udp_address(sitl.ready["mavlink"]),
                      hostile_datagrams(random.Random(11), 24_000, gcs.target), rate_hz=8000)
        gcs.dive(DEPTH_M, position_hz=50.0)
        # its departure seen before the fuzz: the reports that come while the commands below wait for their answers
        # are skipped, and a departure first seen late shortened the dive by as much (1.0-1.6 s under load)
        departed = gcs.wait("GLOBAL_POSITION_INT", lambda m: -m.relative_alt / 1000.0 > MOVED_M).time_boot_ms / 1000.0
        flood.start()
        for _ in range(3):  # a real client is answered while the fuzz runs
            ack = gcs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout=2.0, attempts=5)
            assert ack.result == M.MAV_RESULT_ACCEPTED
            gcs.wait("AUTOPILOT_VERSION")
        dive = fly(gcs, DEPTH_M, timeout_s=60, start_m=0.0)  # from rest at the surface
        flood.join(30)
        assert flood.sent > 20_000
        assert abs(dive.arrived_s - departed - planned_s) < 1.0, (departed, dive, planned_s)
        assert dive.deepest_m < DEPTH_M + 0.1
        hb = gcs.wait("HEARTBEAT", lambda m: m.get_srcSystem() == gcs.target)
        assert hb.custom_mode == GUIDED and hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        assert gcs.read_param("SMC_LAMBDA") == lam
        gcs.wait("POSITION_TARGET_GLOBAL_INT", lambda m: m.alt == -DEPTH_M)  # the reference ends at the goal
        drop = gcs.wait("NAMED_VALUE_FLOAT", lambda m: m.name == "RX_DROP" and m.value > 0)
        summary = gcs.wait_text(lambda text: text.startswith("RX: ") and "bad frames dropped" in text, timeout=15)
        assert int(summary.split()[1]) > 0 and drop.value > 0
    drops = exit_drops(sitl.output)
    assert set(drops) >= {"framing", "crc", "truncated", "unknown_id", "wrong_target"}, drops
    assert "refused" not in drops and set(drops) <= set(rx_drops.REASONS), drops


def test_drop_summaries_fit_a_statustext_and_name_every_reason():
    counts = rx_drops.Counter({reason: 10 ** (i % 6) for i, reason in enumerate(rx_drops.REASONS)})
    lines = rx_drops.statustexts(counts)
    assert lines[0] == f"RX: {sum(counts.values())} bad frames dropped"
    assert all(len(line) <= rx_drops.STATUSTEXT_LEN for line in lines)
    pairs = " ".join(line.removeprefix("RX drops:") for line in lines[1:]).split()
    assert [int(n) for n in pairs[1::2]] == [counts[r] for r in rx_drops.REASONS]
    assert rx_drops.summary(rx_drops.Counter()) == "none"
    assert rx_drops.statustexts(rx_drops.Counter()) == ["RX: 0 bad frames dropped"]
