"""SIM_* faults set over MAVLink on the real `uvsitl run` process (loopback UDP, raw pymavlink)."""

from __future__ import annotations

from tests.sitl_process import ALT_HOLD, GUIDED, MANUAL, SURFACE, Gcs, mavlink2, running

M = mavlink2


def test_a_depth_sensor_dropout_set_by_param_set_drops_alt_hold_to_manual(tmp_path, uvsitl_fleet):
    params = tmp_path / "params.json"
    with running("--params-file", str(params), speedup=20, fleet=uvsitl_fleet) as sitl, Gcs(sitl) as gcs:
        gcs.patient()
        gcs.arm()
        gcs.set_mode(ALT_HOLD)
        assert gcs.set_param("SIM_BARO_DISABLE", 1) == 1
        hb = gcs.wait("HEARTBEAT", lambda m: m.custom_mode == MANUAL, timeout=10)
        assert hb.system_status == M.MAV_STATE_CRITICAL
        gcs.wait_text(lambda text: text == "Depth sensor error!", timeout=5)
        ack = gcs.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ALT_HOLD)
        assert ack.result == M.MAV_RESULT_FAILED
    with running("--params-file", str(params), speedup=20, fleet=uvsitl_fleet) as sitl, Gcs(sitl) as gcs:  # it persists
        gcs.send(M.MAVLink_param_request_read_message(gcs.target, 1, b"SIM_BARO_DISABLE", -1))
        assert gcs.wait("PARAM_VALUE", lambda m: m.param_id == "SIM_BARO_DISABLE").param_value == 1
        ack = gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack.result == M.MAV_RESULT_FAILED


def test_a_leak_with_fs_leak_enable_2_surfaces_the_vehicle(uvsitl_fleet):
    with running(speedup=20, fleet=uvsitl_fleet) as sitl, Gcs(sitl) as gcs:
        gcs.patient()
        assert gcs.set_param("FS_LEAK_ENABLE", 2) == 2
        gcs.arm()
        gcs.set_mode(GUIDED)
        gcs.goto_depth(3.0)
        gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt < -2000, timeout=30)
        assert gcs.set_param("SIM_LEAK", 1) == 1
        hb = gcs.wait("HEARTBEAT", lambda m: m.custom_mode == SURFACE, timeout=10)
        assert hb.system_status == M.MAV_STATE_CRITICAL
        gcs.wait_text(lambda text: text == "Leak Detected", timeout=5)
        gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > -200, timeout=30)
