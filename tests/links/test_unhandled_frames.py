"""Unsupported is not bad: a well-formed frame the vehicle does not handle is ignored silently, as ArduPilot
ignores it, and a request the firmware refuses was read and answered, so neither is a dropped frame; a frame
that fails its CRC is still counted (RX_DROP) and told at DEBUG ("RX: N bad frames dropped")."""

from __future__ import annotations

from firmware_sim.gcs.ftp import Frame, Op
from tests.support.ground_station import Gcs, mavlink2

M = mavlink2


def rx_drop(gcs: Gcs, cond) -> float:
    return gcs.wait("NAMED_VALUE_FLOAT", lambda m: m.name == "RX_DROP" and cond(m.value)).value


def test_unhandled_messages_are_not_bad_frames_but_a_bad_crc_is(running):
    with running(speedup=5) as sitl, Gcs(sitl) as gcs:
        gcs.send(M.MAVLink_gimbal_manager_set_attitude_message(1, 1, 0, 0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0))
        gcs.send(M.MAVLink_gimbal_manager_set_pitchyaw_message(1, M.MAV_COMP_ID_GIMBAL, 0, 0, 0.1, 0.2, 0.0, 0.0))
        gcs.send(M.MAVLink_gimbal_device_attitude_status_message(0, 0, 0, 0, [1.0, 0.0, 0.0, 0.0], 0, 0, 0, 0))
        gcs.send(M.MAVLink_param_ext_request_list_message(1, 1))
        ack = gcs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION)
        assert ack.result == M.MAV_RESULT_FAILED
        gcs.send(M.MAVLink_file_transfer_protocol_message(0, 1, 1, list(Frame(7, 0, Op.NONE).pack())))
        reply = gcs.wait("FILE_TRANSFER_PROTOCOL")
        assert Frame.unpack(bytes(reply.payload)).opcode == Op.ACK
        # requests refused, each answered: an unknown parameter, a value out of range, an interval for no message
        gcs.send(M.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1))
        gcs.send(M.MAVLink_param_set_message(1, 1, b"FS_GCS_TIMEOUT", 1000.0, M.MAV_PARAM_TYPE_REAL32))
        assert gcs.wait("PARAM_VALUE", lambda m: m.param_id == "FS_GCS_TIMEOUT").param_value == 5.0
        assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100_000).result == M.MAV_RESULT_DENIED
        assert rx_drop(gcs, lambda v: True) == 0.0          # streamed after every frame above was handled
        gcs.collect(1.5)                                     # three bad-frame report chances (every 0.5 s)
        assert not [t for t in gcs.texts if "bad frames" in t or "RX drops" in t], gcs.texts

        frame = bytearray(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(gcs.conn.mav))
        frame[-1] ^= 0xFF                                    # the CRC's high byte
        gcs.conn.write(bytes(frame))
        assert rx_drop(gcs, lambda v: v > 0) == 1.0
        report = gcs.wait("STATUSTEXT", lambda m: "bad frames" in m.text)
        assert report.text == "RX: 1 bad frames dropped" and report.severity == M.MAV_SEVERITY_DEBUG
    assert sitl.figures["frames"]["dropped_by_reason"] == {"crc": 1}
