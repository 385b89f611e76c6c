"""SIM_BUOYANCY and a payload drop on the real `uvsitl run` process over loopback UDP: the held depth offset
the paper's SMC leaves under a buoyancy error, SMC_INTEGRAL removing it, and a mission's DO_GRIPPER release
moving the held thrust by payload.weight."""

from __future__ import annotations

from tests.support.ground_station import AUTO, Gcs, mavlink2

M = mavlink2
K0 = 5.0 + 0.001 * (89.0 + 17.8)   # N, Eq. 46's gain at rest with Table 1 (dN = 0)
TAU_S = 89.0 * 0.1 / K0            # s, A s' = D - K0 s / phi: the slow pole of the hold, 1.74 s
IDEAL = ("--set", "sensors.ideal=true", "--set", "thrusters.ideal=true")  # closed forms: exact depth, velocity, thrust


def at_sim_time(gcs: Gcs, seconds: float) -> None:
    """Wait until the vehicle's clock (GLOBAL_POSITION_INT.time_boot_ms) has run `seconds` more."""
    start = gcs.wait("GLOBAL_POSITION_INT").time_boot_ms
    gcs.wait("GLOBAL_POSITION_INT", lambda m: m.time_boot_ms >= start + 1000 * seconds, timeout=10 + seconds)


def streamed(gcs: Gcs, msg_type: str, field: str, count: int = 3, name: str | None = None) -> float:
    """The mean of the next `count` values of a streamed field (NAMED_VALUE_FLOAT picked by name)."""
    values = [getattr(gcs.wait(msg_type, lambda m: name is None or m.name == name), field) for _ in range(count)]
    return sum(values) / count


def hold_3m(gcs: Gcs) -> None:
    """Dive to 3 m and wait for the arrival."""
    gcs.dive(3.0)
    gcs.wait_text(lambda text: text.startswith("Arrived at"), timeout=30)


def test_sim_buoyancy_offsets_the_hold_and_smc_integral_removes_it(running):
    mismatch = -4.5                          # N up, SIM_BUOYANCY - vehicle.N: 4.5 N heavier than the SMC's N^
    buoyancy = 6.0 + mismatch                # N, SIM_BUOYANCY is the net buoyancy (SIM_Submarine.cpp)
    offset_m = 0.1 * -mismatch / (K0 * 5.0)  # phi D / (K0 lambda): 17.6 mm deeper (docs/faults.md)
    with running(*IDEAL, speedup=20) as sitl, Gcs(sitl) as gcs:
        hold_3m(gcs)
        assert gcs.set_param("SIM_BUOYANCY", buoyancy) == buoyancy
        at_sim_time(gcs, 10 * TAU_S)
        assert abs(streamed(gcs, "NAV_CONTROLLER_OUTPUT", "alt_error") - offset_m) < 0.5e-3
        assert abs(streamed(gcs, "NAMED_VALUE_FLOAT", "value", name="THRUST_N") - buoyancy) < 0.05
        assert gcs.set_param("SMC_INTEGRAL", 1) == 1
        at_sim_time(gcs, 5 * TAU_S)
        assert abs(streamed(gcs, "NAV_CONTROLLER_OUTPUT", "alt_error")) < 0.5e-3


def test_a_payload_dropped_by_do_gripper_in_auto_lightens_the_held_thrust_by_its_weight(running):
    weight = 4.0
    with running(*IDEAL, "--set", f"payload.weight={weight}", speedup=20) as sitl, Gcs(sitl) as gcs:
        gcs.patient()
        gcs.upload_mission([(M.MAV_CMD_NAV_WAYPOINT, 30.0, 0.0, -3.0),
                     (M.MAV_CMD_DO_GRIPPER, 1.0, M.GRIPPER_ACTION_RELEASE, 0.0),
                     (M.MAV_CMD_NAV_WAYPOINT, 30.0, 0.0, -3.0)])
        gcs.arm()
        gcs.set_mode(AUTO)
        gcs.wait_text(lambda text: text.startswith("Arrived at"), timeout=30)
        at_sim_time(gcs, 10 * TAU_S)
        carried = streamed(gcs, "NAMED_VALUE_FLOAT", "value", name="THRUST_N")
        gcs.wait_text(lambda text: text == "Gripper load released", timeout=30)
        at_sim_time(gcs, 10 * TAU_S)
        dropped = streamed(gcs, "NAMED_VALUE_FLOAT", "value", name="THRUST_N")
        assert abs(carried - 6.0) < 0.05                  # the paper's N: held thrust U = N at rest
        assert abs(dropped - carried - weight) < 0.05     # lighter by the payload: it pushes down 4 N more


def test_do_gripper_as_a_command_releases_the_payload_and_a_grab_takes_its_weight_back(running):
    """COMMAND_LONG MAV_CMD_DO_GRIPPER (GCS_MAVLINK::handle_command_do_gripper): release lightens the held
    thrust by payload.weight, grab restores it; an unknown action is FAILED and changes nothing."""
    weight = 4.0
    with running(*IDEAL, "--set", f"payload.weight={weight}", speedup=20) as sitl, Gcs(sitl) as gcs:
        hold_3m(gcs)
        thrust = []
        for action, text in ((M.GRIPPER_ACTION_RELEASE, "Gripper load released"),
                             (M.GRIPPER_ACTION_GRAB, "Gripper load grabbed")):
            at_sim_time(gcs, 10 * TAU_S)
            thrust.append(streamed(gcs, "NAMED_VALUE_FLOAT", "value", name="THRUST_N"))
            assert gcs.command(M.MAV_CMD_DO_GRIPPER, 1, action).result == M.MAV_RESULT_ACCEPTED
            gcs.wait_text(lambda t, text=text: t == text)
        at_sim_time(gcs, 10 * TAU_S)
        thrust.append(streamed(gcs, "NAMED_VALUE_FLOAT", "value", name="THRUST_N"))
        assert gcs.command(M.MAV_CMD_DO_GRIPPER, 1, 7).result == M.MAV_RESULT_FAILED
    carried, dropped, grabbed = thrust
    assert abs(carried - 6.0) < 0.05 and abs(dropped - carried - weight) < 0.05 and abs(grabbed - carried) < 0.05
