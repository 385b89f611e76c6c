"""uvsitl as ArduPilot's physics: the JSON interface's packets and replies, the plant under per-thruster PWM, and
the real ArduSub SITL binary (ARDUSUB_BIN) holding depth and diving over `uvsitl physics`, its truth on Zenoh."""

from __future__ import annotations

import json
import math
import re
import socket
import struct

import numpy as np
import pytest
from mcap.reader import make_reader

from firmware_sim.control.energy import GRAVITY
from firmware_sim.errors import UvsitlError
from gcs_tools.logs.foxglove_topics import SCHEMAS, TRUTH
from tests.support.ardupilot_rig import TRUTH_KEY, ardusub_binary, fly_guided_then_hold, physics
from tests.support.zenoh_peers import documented_fields, peer_session, subscribe
from uvsitl.physics.ardupilot_json import (FRAMES, MAGIC_16, MAGIC_32, NO_RANGE_M, JsonPlant, PacketError, ServoPacket,
                                   Step, frame_for, lockstep, parse_servo_packet, reply_line, substeps,
                                   vertical_pwm_us)
from uvsitl.config import load_config
from uvsitl.world.plant import PLANT, WAVES
from uvsitl.world.propulsion import PROPULSION, pwm_of_share, pwm_propulsion_step, propulsion_step
from uvsitl.world.rangefinder import Rangefinder, RangefinderModel
from uvsitl.world.build import plant_from_config


def packet_bytes(count: int, pwm: list[int], rate: int = 400, magic: int = MAGIC_16) -> bytes:
    return struct.pack(f"<HHI{len(pwm)}H", magic, rate, count, *pwm)


def widths(vertical_us: int, frame: str = "vectored", channels: int = 16) -> list[int]:
    """A packet's widths: the frame's vertical motors at vertical_us, the others neutral, one output unused (0)."""
    pwm = [1500] * channels
    for c in FRAMES[frame].channels:
        pwm[c] = vertical_us
    pwm[-1] = 0
    return pwm


def test_servo_packets_of_16_and_32_channels_parse():
    p16 = parse_servo_packet(packet_bytes(7, list(range(1100, 1900, 50)), rate=1200))
    assert (p16.frame_rate_hz, p16.frame_count, p16.pwm_us) == (1200, 7, tuple(range(1100, 1900, 50)))
    p32 = parse_servo_packet(packet_bytes(8, list(range(1000, 1032)), magic=MAGIC_32))
    assert len(p32.pwm_us) == 32 and p32.pwm_us[31] == 1031 and p32.frame_count == 8


@pytest.mark.parametrize("data, why", [
    (b"\x1a\x48\x90", "shorter than its 8-byte header"),
    (packet_bytes(1, [1500] * 16, magic=12345), "magic 12345"),
    (packet_bytes(1, [1500] * 16, magic=MAGIC_32), "means 72"),
    (packet_bytes(1, [1500] * 16) + b"\0", "means 40"),
    (packet_bytes(1, [1500] * 16, rate=0), "frame_rate 0"),
])
def test_a_datagram_that_is_no_servo_packet_is_refused_with_its_reason(data, why):
    with pytest.raises(PacketError, match=why) as caught:
        parse_servo_packet(data)
    assert "\n" not in str(caught.value)


def test_frame_counts_step_resend_or_restart():
    assert lockstep(None, 0) is Step.NEW and lockstep(None, 9) is Step.NEW
    assert lockstep(4, 5) is Step.NEW and lockstep(4, 4) is Step.REPEAT and lockstep(4, 0) is Step.RESTART


def test_the_frame_is_the_vehicles_unless_named_and_must_match_it():
    assert frame_for(None, 2).channels == (4, 5) and frame_for(None, 4).channels == (4, 5, 6, 7)
    assert frame_for("vectored_6dof", 4).name == "vectored_6dof"
    with pytest.raises(UvsitlError, match="--frame vectored has 2 vertical thrusters .* energy.thrusters 4 "
                                          r"\(its frame is vectored_6dof\)"):
        frame_for("vectored", 4)
    with pytest.raises(UvsitlError, match="energy.thrusters 3: no ArduSub frame"):
        frame_for(None, 3)


def test_the_vertical_motors_are_read_and_no_pulse_is_a_stopped_thruster():
    pwm = [1500] * 16
    pwm[4], pwm[5], pwm[6], pwm[7] = 1700, 0, 1300, 1234
    packet = ServoPacket(400, 1, tuple(pwm))
    assert vertical_pwm_us(packet, FRAMES["vectored"]).tolist() == [1700.0, 1500.0]
    assert vertical_pwm_us(packet, FRAMES["vectored_6dof"]).tolist() == [1700.0, 1500.0, 1300.0, 1234.0]


def test_substeps_keep_each_step_within_the_physics_rate():
    assert substeps(400, 1000) == 3 and substeps(1200, 1000) == 1 and substeps(1000, 1000) == 1


def ardupilot_reads(line: bytes) -> dict[str, str]:
    """What ArduPilot 4.7's SIM_JSON parser takes from a reply: for each key it finds with strstr, the text right
    after `":` up to the next ',' or '}' (a number for atof) or ']' (a vector for sscanf "[%f, %f, %f]")."""
    text = line.decode()
    out = {}
    for key in ("timestamp", "gyro", "accel_body", "position", "velocity", "attitude", "rng_1", "voltage",
                "current"):
        at = text.find(f'"{key}"')
        if at >= 0:
            value = text[at + len(key) + 3:]
            out[key] = value[:value.index("]") + 1] if value.startswith("[") else re.match(r"[^,}]*", value)[0]
    return out


def test_the_reply_is_one_line_arduPilots_parser_reads_at_level_attitude():
    line = reply_line(12.5, 3.25, -0.5, 0.2, 7.75, 16.1, 4.5)
    assert line.startswith(b"\n{") and line.endswith(b"}\n") and line.count(b"\n") == 2 and b" " not in line
    reply = json.loads(line)
    assert reply["timestamp"] == 12.5 and reply["position"] == [0, 0, 3.25] and reply["velocity"] == [0, 0, -0.5]
    assert reply["imu"] == {"gyro": [0, 0, 0], "accel_body": [0, 0, 0.2 - GRAVITY]}
    assert reply["attitude"] == [0, 0, 0] and reply["rng_1"] == 7.75
    assert reply["battery"] == {"voltage": 16.1, "current": 4.5}
    seen = ardupilot_reads(line)
    assert float(seen["timestamp"]) == 12.5 and float(seen["rng_1"]) == 7.75
    for vector in ("gyro", "accel_body", "position", "velocity", "attitude"):
        assert [float(x) for x in seen[vector].strip("[]").split(",")] == reply.get(vector, reply["imu"].get(vector))


def test_the_reply_says_no_echo_and_leaves_out_a_sonar_not_fitted():
    assert json.loads(reply_line(1.0, 0.0, 0.0, 0.0, math.inf, 16.0, 1.0))["rng_1"] == NO_RANGE_M
    assert "rng_1" not in json.loads(reply_line(1.0, 0.0, 0.0, 0.0, None, 16.0, 1.0))


@pytest.fixture(scope="module")
def harbour():
    return load_config(None, [], "paper", "harbour")


def json_plant(config, frame: str = "vectored") -> JsonPlant:
    sonar = Rangefinder(RangefinderModel.from_config(config["environment"], config["rangefinder"]))
    return JsonPlant(plant_from_config(config, ideal_thrusters=False), FRAMES[frame], config["sitl"]["physics_hz"],
                     sonar)


def test_at_rest_at_the_surface_the_accelerometer_reads_minus_g_and_time_is_the_frame_counts():
    pool = load_config(None, [], "paper", "pool")  # calm: the paper's vehicle floats (N > 0) at the surface
    plant = json_plant(pool)
    for count in range(401):
        reply = json.loads(plant.answer(parse_servo_packet(packet_bytes(count, widths(1500)))))
    assert reply["timestamp"] == 401 / 400 and reply["position"] == [0, 0, 0.0]
    assert reply["imu"]["accel_body"] == [0, 0, -GRAVITY]
    assert reply["rng_1"] == pool["environment"]["bottom_depth"]


def test_pwm_above_1500_dives_a_resent_packet_is_answered_again_and_a_restart_starts_over(harbour):
    plant = json_plant(harbour)
    for count in range(2000):
        last = plant.answer(parse_servo_packet(packet_bytes(count, widths(1750))))
    truth = plant.truth()
    assert truth["depth_m"] > 1.0 and truth["velocity_mps"] > 0.0 and truth["thrust_n"] > 0.0
    assert truth["pwm_us"] == [1750.0, 1750.0] and truth["frame_count"] == 1999
    assert truth["battery_voltage_v"] < 16.8 and truth["battery_current_a"] > 0.0 and truth["energy_j"] > 0.0
    assert truth["range_m"] == pytest.approx(harbour["environment"]["bottom_depth"] - truth["depth_m"])
    assert plant.answer(parse_servo_packet(packet_bytes(1999, widths(1100)))) == last  # resent: not stepped again
    assert plant.truth() == truth and plant.repeats == 1
    restarted = json.loads(plant.answer(parse_servo_packet(packet_bytes(0, widths(1500)))))
    assert plant.restarts == 1 and restarted["timestamp"] == 1 / 400 and restarted["position"] == [0, 0, 0.0]


def test_the_imu_feels_the_velocity_change_of_every_frame_the_stop_at_the_surface_included(harbour):
    """The specific force sent is the frame's velocity change over its time, less g: integrated, it is the
    plant's velocity, through a climb that ends against the surface (where the plant stops the vehicle)."""
    plant = json_plant(harbour)
    for count in range(1200):
        plant.answer(parse_servo_packet(packet_bytes(count, widths(1800))))  # down some metres
    integrated, stopped = plant.v_mps, 0
    for count in range(1200, 4000):
        before = plant.v_mps
        reply = json.loads(plant.answer(parse_servo_packet(packet_bytes(count, widths(1100)))))  # full up
        integrated += (reply["imu"]["accel_body"][2] + GRAVITY) / 400
        stopped += before < 0.0 and plant.z_m == 0.0
    assert stopped >= 1 and plant.z_m == 0.0  # it climbed to the surface and was stopped there (the chop: again)
    assert integrated == pytest.approx(plant.v_mps, abs=1e-9)


def test_every_truth_field_is_in_the_schema_and_documented(harbour):
    plant = json_plant(harbour)
    plant.answer(parse_servo_packet(packet_bytes(0, widths(1600))))
    assert set(plant.truth()) == set(SCHEMAS[TRUTH]["properties"])
    assert set(plant.truth()) <= documented_fields()
    json.dumps(plant.truth(), allow_nan=False)


def test_the_frame_rate_sets_the_step_and_a_change_of_it_keeps_time_going(harbour):
    plant = json_plant(harbour)
    for count in range(1200):
        plant.answer(parse_servo_packet(packet_bytes(count, widths(1500), rate=1200)))
    for count in range(1200, 1600):
        plant.answer(parse_servo_packet(packet_bytes(count, widths(1500), rate=400)))
    assert plant.time_s == pytest.approx(2.0, abs=1e-12)


def test_the_6dof_frame_dives_on_its_four_vertical_motors_and_ignores_the_others():
    config = load_config(None, [], "bluerov2-heavy", "pool")
    plant = json_plant(config, "vectored_6dof")
    horizontal = widths(1500, "vectored_6dof")
    horizontal[:4] = [1900] * 4
    for count in range(400):
        plant.answer(parse_servo_packet(packet_bytes(count, horizontal)))
    assert plant.truth()["thrust_n"] == 0.0 and plant.truth()["thrust_each_n"] == [0.0] * 4
    for count in range(400, 1200):
        plant.answer(parse_servo_packet(packet_bytes(count, widths(1800, "vectored_6dof"))))
    truth = plant.truth()
    assert truth["depth_m"] > 0.5 and len(set(truth["thrust_each_n"])) == 1 and truth["thrust_each_n"][0] > 0.0


def test_per_thruster_pwm_gives_what_the_shared_command_gives_for_the_same_widths(harbour):
    """The shared path's widths on every thruster, each its own, give its thrust, spin-up and battery."""
    plant = plant_from_config(harbour, ideal_thrusters=False)
    q = plant.row[PLANT.propulsion:WAVES]
    n = int(q[PROPULSION.thrusters])
    shared, own, each_n = plant.start_state(), plant.start_state(), np.zeros(n)
    for command_n in (40.0, 40.0, -20.0, 0.0, 70.0):
        pwm = np.full(n, pwm_of_share(command_n / n, q))
        expected = propulsion_step(command_n, 1e-3, shared, q)
        assert pwm_propulsion_step(pwm, 1e-3, each_n, own, q) == pytest.approx(expected, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(own, shared, rtol=1e-12, atol=1e-12)
        assert each_n.tolist() == pytest.approx([expected / n] * n, rel=1e-12, abs=1e-12)


@pytest.mark.sitl
def test_the_physics_process_answers_in_lockstep_over_udp_and_publishes_its_truth(tmp_path):
    """A real `uvsitl physics`, packets sent as ArduPilot sends them: one reply each, a resent packet answered
    alike, a stray datagram unanswered; the truth on Zenoh and in the MCAP file, which SIGINT finishes."""
    mcap_path = tmp_path / "truth.mcap"
    with physics("--mcap", str(mcap_path)) as (ready, output), peer_session(connect=[ready["zenoh"]]) as session:
        assert ready["frame"] == "vectored" and ready["ardupilot_json"].startswith("udp:127.0.0.1:")
        truth = subscribe(session, TRUTH_KEY)
        address = ("127.0.0.1", int(ready["ardupilot_json"].rpartition(":")[2]))
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as ap:
            ap.settimeout(5.0)
            ap.sendto(b"not a servo packet", address)
            for count in range(800):
                ap.sendto(packet_bytes(count, widths(1750)), address)
                reply = ap.recv(4096)
            ap.sendto(packet_bytes(799, widths(1750)), address)
            assert ap.recv(4096) == reply  # resent: the same answer, the plant not stepped again
            ap.settimeout(0.5)
            with pytest.raises(TimeoutError):
                ap.recv(4096)  # one reply per packet: none left over for the stray datagram
        state = json.loads(reply)
        assert state["timestamp"] == 800 / 400 and state["position"][2] > 0.1 and state["velocity"][2] > 0.0
        seen = truth.wait_for(lambda got: any(json.loads(p)["time_s"] >= 1.9 for k, _, p, _ in got if k == TRUTH_KEY))
        last = json.loads(seen[-1][2])
        assert last["version"] == 1 and last["sysid"] == 1 and last["pwm_us"] == [1750.0, 1750.0]
        assert 0.0 < last["depth_m"] <= state["position"][2] and last["thrust_n"] > 0.0
    assert any("no servo packet dropped so far: 1 (the last: servo packet magic" in line for line in output.tail), \
        output.text()
    with open(mcap_path, "rb") as f:
        messages = [(channel.topic, json.loads(message.data)) for _, channel, message in make_reader(f).iter_messages()]
    assert {topic for topic, _ in messages} == {TRUTH} and messages[-1][1]["time_s"] >= 1.9
    assert set(SCHEMAS[TRUTH]["properties"]) == set(messages[-1][1])


@pytest.mark.parametrize("args, why", [
    (["--ardupilot-json", "localhost:nine"], "--ardupilot-json 'localhost:nine': expected \\[HOST:\\]PORT"),
    (["--vehicle", "bluerov2-heavy", "--frame", "vectored"], "--frame vectored has 2 vertical thrusters"),
    (["--zenoh-mavlink"], "--zenoh-mavlink: `uvsitl physics` has no MAVLink"),
])
def test_a_physics_command_mistake_is_one_line_and_exit_code_2(uvsitl, args, why):
    out = uvsitl("physics", "--no-zenoh", *args)
    assert out.returncode == 2 and re.fullmatch(f"uvsitl: error: {why}.*\n", out.stderr), out.stderr


def test_a_port_in_use_is_one_line_and_exit_code_2(uvsitl):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        out = uvsitl("physics", "--no-zenoh", "--ardupilot-json", port, timeout_s=300)
    assert out.returncode == 2 and out.stderr == \
        f"uvsitl: error: --ardupilot-json: cannot listen on udp:127.0.0.1:{port}: Address already in use\n"


@pytest.mark.sitl
@pytest.mark.parametrize("vehicle, frame", [("paper", "vectored"), ("bluerov2-heavy", "vectored_6dof")])
def test_real_ardusub_holds_depth_and_dives_on_uvsitl_plant_with_its_truth_on_zenoh(vehicle, frame):
    """The paper's vehicle on ArduSub's vectored frame and the BlueROV2 Heavy on vectored_6dof, calm water."""
    ardusub_binary()
    flight = fly_guided_then_hold(["--vehicle", vehicle], frame, goal_m=5.0, hold_s=10.0, speedup=10.0)
    print(f"\n{vehicle} ({frame}): {flight}")
    assert flight.travel_s is not None and flight.final_error_m < 0.1, flight  # GUIDED: there, within 10 cm
    assert abs(flight.hold_mean_m - flight.goal_m) < 0.1, flight  # ALT_HOLD keeps the depth GUIDED reached ...
    assert flight.hold_rms_m < 0.03, flight  # ... within a few cm
    assert abs(flight.estimate_offset_m) < 0.03, flight  # its depth is the plant's: BARO_SPEC_GRAV as its water's
    assert len(flight.last_truth["pwm_us"]) == len(FRAMES[frame].channels) and flight.last_truth["energy_j"] > 0.0
