"""The SITL's compiled spans (uvsitl.sitl.fast_loop) against its tick-by-tick loop: the same run bit for bit.

Each scenario runs the real Sitl loop in-process twice, with spans and without (every tick through
Autopilot.tick), with the same commands delivered at the same simulated ticks, and compares everything
that leaves the vehicle (every message, every event) and its final state with ==, not a tolerance: with the
realistic sensors of the defaults (the Bar30's noise and the accelerometer's, drawn in blocks the spans cross)
and with the ideal sensor, the depth flown by the SMC and by ArduSub's depth controller.
"""

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

import firmware_sim.flight.spans
from firmware_sim.control.smc import DESIGN, smc_design, smc_law
from firmware_sim.flight.fast_tick import SETTINGS, SPAN
from tests.support.ground_station import POSITION_MASK
from uvsitl.config import load_config
from uvsitl.sitl import fast_loop, params_file
from uvsitl.sitl.planes import TelemetryPlanes
from uvsitl.sitl.vehicle import Sitl, SitlOptions

VEHICLE_N = load_config().vehicle().N  # N, SIM_BUOYANCY's default: the net buoyancy (4 N less: heavier)
GUIDED, AUTO = 4, 3
WP = mavlink2.MAV_CMD_NAV_WAYPOINT
GCS = mavlink2.MAVLink(None, 255, 190)
DECODER = mavlink2.MAVLink(None, 1, 1)


@pytest.fixture(scope="module")
def config():
    """The shipped defaults: the T200s on (their state checkpointed with the spans), the ESC's dead band stepped
    over by the motor output, so a hold stays in the SMC's boundary layer and runs as spans to compare."""
    return load_config()


def command(cmd: int, *params: float):
    p = [float(x) for x in params] + [0.0] * (7 - len(params))
    return mavlink2.MAVLink_command_long_message(1, 1, cmd, 0, *p)


ARM = command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1)
DISARM = command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0)


def mode(number: int):
    return command(mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)


def goal(depth_m: float):
    """A GUIDED goal as ArduSub flies it: at the vehicle's own lat/lon (home's), the position used."""
    lat, lon, *_ = load_config()["position"]["home"]
    return mavlink2.MAVLink_set_position_target_global_int_message(
        0, 1, 1, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, POSITION_MASK, round(lat * 1e7), round(lon * 1e7),
        -depth_m, 0, 0, 0, 0, 0, 0, 0, 0)


def param(name: str, value: float):
    return mavlink2.MAVLink_param_set_message(1, 1, name.encode(), value, mavlink2.MAV_PARAM_TYPE_REAL32)


def stick(z: int):
    return mavlink2.MAVLink_manual_control_message(1, 0, 0, z, 0, 0)


def mission_item(seq: int, depth_m: float, hold_s: float = 0.0):
    frame = mavlink2.MAV_FRAME_GLOBAL if seq == 0 else mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT
    return {"command": WP, "frame": frame, "param1": hold_s, "param2": 0.0, "param3": 0.0, "param4": 0.0,
            "x": 0, "y": 0, "z": -depth_m}


LISTEN = "a station starts listening"
SCENARIOS = {
    "guided dive then hold": ([(0.5, ARM), (0.5, mode(GUIDED)), (1.0, goal(12.0))], 60.0, None),
    "nobody listens, then a station": ([(0.0, "silence"), (0.5, ARM), (0.5, mode(GUIDED)), (1.0, goal(12.0)),
                                        (37.3, LISTEN)], 60.0, None),
    "disarmed idle": ([], 20.0, None),
    "auto mission": ([(0.5, ARM), (1.0, mode(AUTO))], 60.0, [mission_item(0, 0.0), mission_item(1, 4.0, 2.0),
                                                             mission_item(2, 2.0), mission_item(3, 5.0)]),
    "a fault and its end": ([(0.5, ARM), (0.5, mode(GUIDED)), (1.0, goal(6.0)), (12.0, param("SIM_CUR_N", 20.0)),
                             (14.0, param("SIM_CUR_N", 0.0)), (24.0, param("SIM_ENGINE_FAIL", 1.0)),
                             (24.0, param("SIM_ENGINE_MUL", 0.5)), (26.0, param("SIM_ENGINE_FAIL", 0.0))], 40.0, None),
    "failsafes that trip inside spans": ([(0.0, "silence"), (0.5, ARM), (0.5, mode(GUIDED)), (1.0, goal(12.0)),
                                          (2.0, param("BATT_CAPACITY", 40.0)), (2.0, param("BATT_LOW_MAH", 32.0)),
                                          (12.03, param("FS_DEPTH_MAX", 5.0))], 40.0, None),
    "integral surface after a buoyancy error": ([(0.5, ARM), (0.5, param("SMC_INTEGRAL", 1.0)), (0.5, mode(GUIDED)),
                                                 (1.0, goal(6.0)), (12.0, param("SIM_BUOYANCY", VEHICLE_N - 4.0)),
                                                 (14.0, param("SIM_BUOYANCY", VEHICLE_N))], 40.0, None),
    "a pressure dropout dead-reckoned, then disarmed": ([(0.5, ARM), (0.5, mode(GUIDED)), (1.0, goal(6.0)),
                                                         (12.0, param("SIM_BARO_DISABLE", 1.0)),
                                                         (12.5, param("SIM_BARO_DISABLE", 0.0)), (13.0, DISARM)],
                                                        30.0, None),
    "alt hold and the pilot's stick": ([(0.5, ARM), (0.5, mode(2)), (2.0, stick(200)), (5.0, stick(500)),
                                        (15.0, goal(3.0))], 40.0, None),
}


class Plane:
    """A telemetry plane that keeps what it is handed, in order (the events, the snapshots)."""

    def __init__(self):
        self.got = []

    def publish_events(self, events):
        self.got.append(("events", events))

    def publish_telemetry(self, snapshot):
        self.got.append(("telemetry", snapshot))

    def set_params(self, params):
        pass


def fly(config, tmp_path, actions, duration_s, mission, spans, plane=None):
    """A run's messages (as the firmware queued them, with their link), events, final state and the number of
    ticks Autopilot.tick ran; plane (a Plane) is fed at Zenoh's 20 Hz, the spans then flying through its
    publishing ticks."""
    path = tmp_path / f"p{spans}.json"
    if mission is not None:
        params_file.save(path, params_file.Stored({}, mission))
    sitl = Sitl(config, SitlOptions(sysid=1, speedup=None, listen=("127.0.0.1", 0), outs=(), params_file=path,
                                    duration_s=duration_s))
    sitl._quiet_spans = spans
    if plane is not None:
        sitl.planes = TelemetryPlanes(((plane, 0.05),), sitl.autopilot, sitl.autopilot_hz)
    ap, sent, events, pending, listening = sitl.autopilot, [], [], list(actions), [True]
    real_tick, real_window, real_outgoing, real_events = ap.tick, ap.quiet_window, ap.drain_outgoing, ap.drain_events
    ticks = []

    def tick(reading):
        while pending and pending[0][0] <= reading.time_s:
            action = pending.pop(0)[1]
            if isinstance(action, str):
                listening[0] = action == LISTEN
                continue
            msg = DECODER.decode(bytearray(action.pack(GCS)))
            sent.extend((reply, 0) for reply in ap.handle_message(msg, 0, reading.time_s))
        ticks.append(reading.time_s)
        return real_tick(reading)

    def window(next_tick_s):
        w = real_window(next_tick_s)
        return w if w is None or not pending else w._replace(until_s=min(w.until_s, pending[0][0]))

    def drain(real, into):
        def drained():
            out = real()
            into.extend(out)
            return out
        return drained

    real_absorb, acted = ap.absorb_span, []

    def absorb_span(*args):
        out = real_absorb(*args)
        if out is not None:
            acted.append(out)
        return out

    ap.tick, ap.quiet_window, ap.absorb_span = tick, window, absorb_span
    ap.drain_outgoing, ap.drain_events = drain(real_outgoing, sent), drain(real_events, events)
    sitl._listened = lambda: listening[0]  # a station is there (but after "silence"): every stream is built
    assert sitl.run() == 0
    messages = [(m.to_dict(), link) for m, link in sent]
    final = {"plant": (sitl.z_m, sitl.v_mps, sitl.thrust_n, sitl.now_us, *sitl.plant_state),
             "state": {f: getattr(ap.state, f) for f in ap.state.__slots__},
             "estimate": ap.estimator.filter_state, "snapshot": ap.snapshot(), "smc_integral": ap.smc_integral,
             "battery": (ap.battery.energy_j, ap.battery.consumed_mah, ap.battery.current_a, ap.battery.voltage_v),
             "depth control": controller_state(ap.depth_control)}
    return messages, events, final, len(ticks), len(acted)


def controller_state(control) -> dict:
    """The depth controller's own state: ArduSub's controller's rows as lists, its other fields but the parameter
    table (the vehicle's own object); nothing for the SMC, whose state is the autopilot's."""
    return {name: value.tolist() if isinstance(value, np.ndarray) else value
            for name, value in vars(control).items() if name != "params"}


@pytest.mark.parametrize("kind", ["smc", "ardusub"], ids=["SMC", "ArduSub's controller"])
@pytest.mark.parametrize("ideal", [False, True], ids=["realistic sensors", "ideal sensor"])
@pytest.mark.parametrize("name", SCENARIOS)
def test_spans_fly_the_tick_by_tick_run_bit_for_bit(config, tmp_path, name, ideal, kind):
    """With realistic sensors a telemetry plane is fed too (a fleet's vehicle: spans cut at its 20 Hz, each
    publishing at its end); with the ideal sensor none, the spans as long as the firmware lets them be."""
    config = config.with_overrides([f"sensors.ideal={str(ideal).lower()}", f"controller.kind={kind}"])
    actions, duration_s, mission = SCENARIOS[name]
    plane, plane_1 = (None, None) if ideal else (Plane(), Plane())
    messages, events, final, python_ticks, acted = fly(config, tmp_path, actions, duration_s, mission, spans=True,
                                                       plane=plane)
    messages_1, events_1, final_1, all_ticks, _ = fly(config, tmp_path, actions, duration_s, mission, spans=False,
                                                      plane=plane_1)
    assert all_ticks == round(duration_s * 400) + 1
    assert python_ticks < all_ticks / 4  # most ticks ran compiled: the comparison is not of two per-tick runs
    assert final == final_1
    assert events == events_1
    assert len(messages) == len(messages_1) and messages == messages_1
    if plane is not None:
        assert len(plane.got) > duration_s * 20 and plane.got == plane_1.got
    if name.startswith("nobody"):  # the streams a late station gets are those of a run that built them all along
        always, *_ = fly(config, tmp_path, SCENARIOS["guided dive then hold"][0], duration_s, mission, spans=False)
        late = [m for m in always if m[0].get("time_boot_ms", 0) > 37300]
        assert late and all(m in messages for m in late)


def test_the_scenarios_flew_what_they_say(config, tmp_path):
    """The dive arrived and held, the integral surface held the buoyancy error, the mission reached its items, the
    failsafes tripped, and through the pressure dropout the estimate went on moving."""
    _, events, final, *_ = fly(config, tmp_path, *SCENARIOS["guided dive then hold"], spans=True)
    assert [e["type"] for e in events if e["type"] == "arrival" and e["target_depth_m"] == 12.0] == ["arrival"]
    assert abs(final["plant"][0] - 12.0) < 0.01
    actions, _, mission = SCENARIOS["integral surface after a buoyancy error"]
    _, events, final, *_ = fly(config, tmp_path, actions, 13.99, mission, spans=True)  # the 4 N just before it ends
    assert 0.25 * steady_integral(config, 4.0) < final["smc_integral"][0] < steady_integral(config, 4.0)
    _, events, final, *_ = fly(config, tmp_path, *SCENARIOS["auto mission"], spans=True)
    assert [e["seq"] for e in events if "seq" in e] == [1, 2, 3]
    assert final["snapshot"]["mode"] == "ALT_HOLD"
    _, events, final, _, acted = fly(config, tmp_path, *SCENARIOS["failsafes that trip inside spans"], spans=True)
    assert {e.get("failsafe") for e in events} >= {"battery_low", "depth"} and acted >= 2
    fresh = tmp_path / "dropout"  # without the parameters the failsafe scenario saved
    fresh.mkdir()
    messages, events, *_ = fly(config, fresh, *SCENARIOS["a pressure dropout dead-reckoned, then disarmed"], spans=True)
    assert "sensor" in {e.get("failsafe") for e in events}
    dropped = [-m["relative_alt"] / 1000.0 for m, _ in messages
               if m["mavpackettype"] == "GLOBAL_POSITION_INT" and 12_000 <= m["time_boot_ms"] < 12_500]
    assert len(dropped) >= 2 and dropped[-1] > dropped[0] + 0.01  # the estimate dives on, on the accelerometer


def steady_integral(config, force_n: float) -> float:
    """int(e) (m s) that holds a steady extra force_n (N, + down) at rest on the depth (e = e' = 0): the integral
    surface's s = lambda^2 int(e) must make the boundary layer's -K s / phi cancel it (firmware_sim.control.smc)."""
    design = smc_design(config.vehicle(), config.controller(), config.thrust())
    _, _, gain = smc_law(6.0, 0.0, 6.0, 0.0, 0.0, 0.0, design)
    return force_n * design[DESIGN.phi] / (gain * design[DESIGN.lam] ** 2)


def test_the_window_rows_match_the_kernels_fields(config, tmp_path):
    sitl = Sitl(config, SitlOptions(sysid=1, speedup=None, listen=("127.0.0.1", 0), outs=(), duration_s=0.1))
    assert sitl.run() == 0
    window = sitl.autopilot.quiet_window(sitl.now_us / 1e6 + 0.0025)
    assert window is not None and window.state.shape == (SPAN.size,)
    assert window.settings.shape == (SETTINGS.size,)


def test_the_spans_kernel_depends_on_the_file_declaring_its_window():
    """numba's cache sees fly_quiet's own file only; it makes a QuietWindow of a plain tuple, by position, so a
    reordered declaration there must change its cache's key too."""
    assert firmware_sim.flight.spans.__file__ in fast_loop.fly_quiet.source_files()
