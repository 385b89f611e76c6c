"""Unsupported is not bad: a well-formed frame the vehicle does not handle is ignored silently, as ArduPilot
ignores it; a frame that fails its CRC is still counted (RX_DROP) and announced ("RX: N bad frames dropped")."""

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
        assert rx_drop(gcs, lambda v: True) == 0.0          # streamed after every frame above was handled
        gcs.collect(1.5)                                     # three bad-frame report chances (every 0.5 s)
        assert not [t for t in gcs.texts if "bad frames" in t or "refused" in t], gcs.texts

        frame = bytearray(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(gcs.conn.mav))
        frame[-1] ^= 0xFF                                    # the CRC's high byte
        gcs.conn.write(bytes(frame))
        assert rx_drop(gcs, lambda v: v > 0) == 1.0
        report = gcs.wait("STATUSTEXT", lambda m: "bad frames" in m.text)
        assert report.text == "RX: 1 bad frames dropped"
    assert sitl.figures["frames"]["dropped_by_reason"] == {"crc": 1}
