"""SIM_* faults set over MAVLink on the real `uvsitl run` process (loopback UDP, raw pymavlink)."""

from __future__ import annotations

from tests.support.ground_station import ALT_HOLD, MANUAL, SURFACE, Gcs, mavlink2

M = mavlink2


def test_a_depth_sensor_dropout_set_by_param_set_drops_alt_hold_to_manual(running, tmp_path):
    params = tmp_path / "params.json"
    with running("--params-file", str(params), speedup=20) as sitl, Gcs(sitl) as gcs:
        gcs.patient()
        gcs.arm()
        gcs.set_mode(ALT_HOLD)
        assert gcs.set_param("SIM_BARO_DISABLE", 1) == 1
        hb = gcs.wait("HEARTBEAT", lambda m: m.custom_mode == MANUAL, timeout=10)
        assert hb.system_status == M.MAV_STATE_CRITICAL
        gcs.wait_text(lambda text: text == "Depth sensor error!", timeout=5)
        ack = gcs.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ALT_HOLD)
        assert ack.result == M.MAV_RESULT_FAILED
    with running("--params-file", str(params), speedup=20) as sitl, Gcs(sitl) as gcs:   # it persists
        assert gcs.read_param("SIM_BARO_DISABLE") == 1
        ack = gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack.result == M.MAV_RESULT_FAILED


def test_a_leak_with_fs_leak_enable_2_surfaces_the_vehicle(running):
    with running(speedup=20) as sitl, Gcs(sitl) as gcs:
        assert gcs.set_param("FS_LEAK_ENABLE", 2) == 2
        gcs.dive(3.0)
        gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt < -2000, timeout=30)
        assert gcs.set_param("SIM_LEAK", 1) == 1
        hb = gcs.wait("HEARTBEAT", lambda m: m.custom_mode == SURFACE, timeout=10)
        assert hb.system_status == M.MAV_STATE_CRITICAL
        gcs.wait_text(lambda text: text == "Leak Detected", timeout=5)
        gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > -200, timeout=30)
