"""The autopilot: an ArduSub-compatible MAVLink vehicle flying the depth axis with the EET planner and the SMC.

Pure logic: time comes in with every call (simulated seconds), messages come in as pymavlink objects and
go out as pymavlink objects for the transport to pack. Behaviour follows ArduSub (GCS_MAVLink_Sub.cpp,
mode_*.cpp, failsafe.cpp, GCS_Common.cpp); docs/sitl.md, Looking like ArduSub, has the conventions. tick()
runs the fast loop of firmware_sim.vehicle.scheduler's table, whose slower tasks (failsafes, pre-arm checks) run at
their rates; the GCS message handlers are firmware_sim.gcs.handlers's, each mode's behaviour
firmware_sim.flight.flight_modes'.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle import failsafe as fs
from firmware_sim.estimation.battery import Battery
from firmware_sim.estimation.depth_estimate import ALPHA_BETA, DepthEstimator, DepthSensorConfig
from firmware_sim.control.energy import PowerModel, PowerTable, plan_energy_j
from firmware_sim.errors import PlanError, UvsitlError
from firmware_sim.vehicle.failsafe import FailsafeConfig, FailsafeInputs, FailsafeMonitor, Trip
from firmware_sim.gcs.handlers import GcsMavlink
from firmware_sim.gcs.ftp import FtpServer
from firmware_sim.control.guidance import Guidance
from firmware_sim.gcs.mission_link import MissionLink
from firmware_sim.model import ControllerConfig, PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.flight.flight_modes import DEPTH_CONTROLLED, FLIGHT_MODES, SUPPORTED, RangeHold
from firmware_sim.vehicle.modes import Mode
from firmware_sim.vehicle.params import (ARMING_CHECK_ALL, ARMING_CHECK_BARO, ARMING_CHECK_BATTERY, FRESH_WATER_KGM3,
                                  ParamTable, param_specs)
from firmware_sim.estimation.rangefinder import RNGFND_TYPE_MAVLINK, RangeFilter, RangefinderConfig, filter_range, in_range
from firmware_sim.vehicle.scheduler import FAST_LOOP, SLOW_TASKS, Scheduler
from firmware_sim.control.smc import smc_design, smc_integrate, smc_law
from firmware_sim.control.smc_watch import SmcWatch
from firmware_sim.gcs.streams import GROUPS, StreamRates, StreamScheduler
from firmware_sim.gcs.sys_files import tasks_txt
from firmware_sim.gcs.telemetry import BUILDERS, VehicleState
from firmware_sim.control.trajectory import ROW_FIELDS, Trajectory

SAME_GOAL_M = 1e-3               # a goal this close to the current one is the same goal
PILOT_REACH = 0.9                # share of the thrust-bound terminal speed a pilot's rate may ask
STATUSTEXT_LEN = 50
REFUSALS_SHOWN_PER_S = 5         # refusal texts per simulated second; a flood of bad requests cannot drown the links
_SEVERITY = {name: getattr(mavlink2, "MAV_SEVERITY_" + name)
             for name in ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG")}
_CONFIG_PREFIXES = ("SMC_", "EET_", "THR_", "VEH_", "FS_DEPTH_MAX", "RNGFND1_")
_NO_PLAN = np.zeros((1, len(ROW_FIELDS)))  # the table a disarmed quiet window hands fast_tick (never read)


class SensorReading(NamedTuple):
    """What the firmware sees each autopilot tick (a NamedTuple: immutable, and built 400 times a simulated
    second, where a frozen dataclass costs four times as much).

    time_s: simulated time since boot (s); pressure_pa: absolute pressure of the external depth sensor's
    latest sample; temperature_c: water temperature; velocity_mps: a perfect vertical velocity (m/s, down) from
    the ideal sensor, None to make the firmware estimate it; depth_healthy: False when the sensor dropped out;
    leak: the leak detector reports water (ArduSub's AP_LeakDetector); accel_mps2: the accelerometer's vertical
    reading (m/s^2, + down), None without one; pressure_time_s: when the pressure sample was taken (s; None:
    at time_s), so the firmware fuses a sample once, when it is new; range_m: the downward rangefinder's
    distance to the seafloor (m; math.inf: no echo within its reach), None: no reading this tick.
    """

    time_s: float
    pressure_pa: float
    temperature_c: float
    velocity_mps: float | None
    depth_healthy: bool = True
    leak: bool = False
    accel_mps2: float | None = None
    pressure_time_s: float | None = None
    range_m: float | None = None


@dataclass(frozen=True)
class FirmwareConfig:
    """Everything the firmware is built from; the parameter table's defaults come from here.

    From a uvsitl Config: FirmwareConfig(vehicle=..., ..., sysid=..., **firmware_settings(config.data)).

    battery_wh: capacity (Wh) of a battery of battery_cells Li-ion cells; sysid: MAVLink system id;
    arrival_tolerance_m: how close to the goal after the planned arrival time counts as arrived;
    surface_depth_m: shallower than this is at the surface (ArduSub SURFACE_DEPTH);
    motor_dead_band_us: the ESCs' dead band (us either side of 1500) the motor output steps over
    (firmware_sim.control.thrusters.motor_pwm_us).
    """

    vehicle: VehicleModel = field(default_factory=VehicleModel)
    thrust: ThrustConfig = field(default_factory=ThrustConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    power: PowerModel = field(default_factory=PowerModel)
    battery_wh: float = 200.0
    sysid: int = 1
    battery_cells: int = 4
    failsafe: FailsafeConfig = field(default_factory=FailsafeConfig)
    streams: StreamRates = field(default_factory=StreamRates)
    depth_sensor: DepthSensorConfig = field(default_factory=DepthSensorConfig)
    arrival_tolerance_m: float = 0.1
    surface_depth_m: float = 0.1
    motor_dead_band_us: float = 0.0
    rangefinder: RangefinderConfig = field(default_factory=RangefinderConfig)


def firmware_settings(sections: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """FirmwareConfig keyword arguments from the `failsafe`, `streams`, `autopilot`, `sensors` and `rangefinder`
    config sections.

    The caller adds vehicle, thrust, controller, planner, power, battery_wh and sysid; the hydrostatics
    come from the same `sensors` section the simulated sensor uses, so pressure converts back exactly.
    """
    f, a, s, r = sections["failsafe"], sections["autopilot"], sections["sensors"], sections["rangefinder"]
    return {
        "failsafe": FailsafeConfig(f["gcs_enable"], f["gcs_timeout"], f["gcs_sysid"], f["pilot_input"],
                                   f["pilot_timeout"], f["leak_enable"], f["batt_low_mah"], f["batt_low_act"],
                                   f["batt_crt_mah"], f["batt_crt_act"]),
        "streams": StreamRates(**{g.param: sections["streams"][g.param.lower()] for g in GROUPS}),
        "depth_sensor": DepthSensorConfig(s["water_density"], s["gravity"], s["atmosphere_pa"],
                                          a["velocity_filter_alpha"], a["accel_filter_tau"], a["inertial_nav_tc"]),
        "battery_cells": a["battery_cells"],
        "arrival_tolerance_m": a["arrival_tolerance"],
        "surface_depth_m": a["surface_depth"],
        "motor_dead_band_us": a["motor_dead_band_us"],
        "rangefinder": RangefinderConfig(r["fitted"], r["min_range"], r["max_range"]),
    }


class QuietWindow(NamedTuple):
    """Ticks that are nothing but fast_tick's arithmetic: those before until_s (s), on state and settings
    (fast_tick's STATE_FIELDS and SETTING_FIELDS rows), the plan's table, the SMC design and the power table;
    the scheduled tasks are next due at tasks_due (s, task_periods apart: Scheduler.deadlines)."""

    until_s: float
    state: np.ndarray
    settings: np.ndarray
    table: np.ndarray
    design: np.ndarray
    power: PowerTable
    tasks_due: np.ndarray
    task_periods: np.ndarray


class Autopilot(GcsMavlink):
    """One vehicle's firmware. See the module docstring and the interface contract."""

    def __init__(self, config: FirmwareConfig, stored_params: dict[str, float] | None = None,
                 stored_mission: list[dict] | None = None) -> None:
        self.config = config
        self.params = ParamTable(param_specs(config))
        self._outgoing: list[tuple[object, int | None]] = []
        self._events: list[dict] = []
        self._refusal_second = -1       # the simulated second the refusal count is for
        self._refusals_this_second = 0
        self.state = VehicleState(thrusters=config.power.thrusters, motor_dead_band_us=config.motor_dead_band_us)
        self._time_s = 0.0
        self.restore_problems = self.params.restore(stored_params or {})   # for the shell to log too
        for problem in self.restore_problems:
            self._announce("statustext", f"Param ignored: {problem}", "WARNING")
        self.sysid = config.sysid
        self.battery = Battery(config.power, config.battery_cells)
        self._rebuild_models()
        self.streams = StreamScheduler({g.param: self.params.values["SR0_" + g.param] for g in GROUPS})
        self.ftp = FtpServer(self.params, {"tasks.txt": lambda: tasks_txt(self.streams)})
        self.estimator = DepthEstimator(self._depth_sensor())
        self.failsafes = FailsafeMonitor()
        self._fs_inputs = FailsafeInputs()
        self.scheduler = Scheduler(SLOW_TASKS, [getattr(self, task.method) for task in SLOW_TASKS])
        self._fast_loop = [getattr(self, task.method) for task in FAST_LOOP]
        self._after_scheduled = self._fast_loop[[task.method for task in FAST_LOOP].index("_run_scheduled") + 1:]
        self._thrust_cmd_n = 0.0
        try:
            self.mission = MissionLink(stored_mission, self.planner.max_depth_m, self._event)
        except UvsitlError as exc:
            self.mission = MissionLink(None, self.planner.max_depth_m, self._event)
            self._announce("statustext", f"Stored mission ignored: {exc}"[:STATUSTEXT_LEN], "WARNING")
        self.guidance = Guidance()
        self.pilot_reference: list[float] | None = None  # [t s, z_d m, v_d m/s] of a pilot's rate in ALT_HOLD
        self.smc_integral = (0.0, math.nan)  # int(e) (m s) of the integral surface and when it last grew (s)
        self.range_hold = RangeHold()   # SURFTRAK: where the pilot took the throttle
        self.range_filter: RangeFilter | None = None   # the good ranges low-passed, which SURFTRAK follows
        self.smc_watch = SmcWatch()
        self._last_tick_s: float | None = None
        # quiet_window's settings row and SMC design, with what they were made of (remade when that changes)
        self._quiet_settings: tuple[tuple, np.ndarray | None] = ((), None)
        self.streaming = True  # False: nothing receives the streams, so they are not built (ArduPilot sends
                               # only on active channels); their deadlines still run, so a station gets them in phase
        self._announce("statustext", "ArduSub V4.5.0 (uvsitl EET+SMC depth autopilot)", "INFO")
        for msg_id in (mavlink2.MAVLINK_MSG_ID_HOME_POSITION, mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN):
            self._outgoing.extend((msg, None) for msg in BUILDERS[msg_id](self.state))  # home is set at boot

    # ---- the contract ------------------------------------------------------------------------------------

    def tick(self, reading: SensorReading) -> float:
        """One autopilot cycle at reading.time_s: the fast loop of scheduler.FAST_LOOP; returns thrust U (N)."""
        for task in self._fast_loop:
            task(reading)
        return self.state.thrust_n

    def _read_sensors(self, reading: SensorReading) -> None:
        """The battery's draw since the last tick, and depth and climb rate from the pressure sensor and the
        accelerometer; while the pressure sensor is out (unhealthy) the estimate dead-reckons on a healthy
        accelerometer (DepthEstimator.hold) and the depth-holding modes see the sensor unhealthy."""
        t = reading.time_s
        st = self.state
        if self._last_tick_s is not None and t > self._last_tick_s:
            self.battery.drain(st.thrust_n, t - self._last_tick_s, self.params.values["BATT_CAPACITY"])
        self._last_tick_s = t
        self._time_s = t
        self._roll_refusal_second()
        est = self.estimator
        v, a = reading.velocity_mps, reading.accel_mps2
        accel_ok = a is not None and math.isfinite(a)
        healthy = (reading.depth_healthy and math.isfinite(reading.pressure_pa) and (v is None or math.isfinite(v))
                   and (a is None or accel_ok))
        if healthy:
            est.update(t, reading.pressure_pa, v, a, reading.pressure_time_s)
            st.pressure_pa = reading.pressure_pa
        else:  # the pressure sensor out: an inertial estimate dead-reckons on a healthy accelerometer
            est.hold(t, a if accel_ok else None)
        st.time_s, st.depth_m, st.velocity_mps, st.accel_mps2 = t, est.depth_m, est.velocity_mps, est.accel_mps2
        st.temperature_c, st.depth_healthy, st.leak = reading.temperature_c, healthy, reading.leak
        if reading.range_m is not None:
            st.range_m = reading.range_m
            if st.rangefinder and in_range(st.range_m, st.range_min_m, st.range_max_m):
                self.range_filter = filter_range(self.range_filter, t, st.range_m)

    def _run_scheduled(self, reading: SensorReading) -> None:
        self.scheduler.run_due(reading.time_s)

    def _update_flight_mode(self, reading: SensorReading) -> None:
        """The mode's guidance, which may change the mode, then the thrust of the mode in force; 0 disarmed."""
        st, t = self.state, reading.time_s
        if not st.armed:
            self.smc_watch.reset()
            self._thrust_cmd_n = 0.0
            return
        FLIGHT_MODES[st.mode].navigate(self, t)
        self._thrust_cmd_n = FLIGHT_MODES[st.mode].thrust(self, t)

    def _motors_output(self, reading: SensorReading) -> None:
        st, bat = self.state, self.battery
        st.thrust_n = self._thrust_cmd_n
        st.energy_j, st.consumed_mah, st.current_a, st.voltage_v = (bat.energy_j, bat.consumed_mah, bat.current_a,
                                                                    bat.voltage_v)

    def _update_send(self, reading: SensorReading) -> None:
        t = reading.time_s
        due = self.streams.due(t)
        if due and self.streaming:
            self._refresh_mission_state()
            st = self.state
            for msg_id in due:
                for msg in BUILDERS[msg_id](st):
                    self._outgoing.append((msg, None))
        self._outgoing.extend(self.mission.drain_outgoing(t))

    def quiet_window(self, next_tick_s: float) -> QuietWindow | None:
        """The ticks from next_tick_s (s) on that fast_tick may run instead of tick(), for readings as the last's
        (healthy, no leak, a perfect velocity or an accelerometer); None when the tick at next_tick_s needs tick().

        Such ticks come before the next stream deadline (streaming; else absorb_span catches the deadlines
        up) or refusal-count roll, with no mission upload running, disarmed or tracking a plan with nothing
        else to do: GUIDED, ALT_HOLD with the stick neutral, AUTO or SURFACE before the arrival. fast_tick refuses
        the ticks it cannot do alone; the scheduled tasks due among them absorb_span runs afterwards.
        """
        st, g, est = self.state, self.guidance, self.estimator
        until = self.streams.next_due_s if self.streaming else math.inf
        if self._refusals_this_second > REFUSALS_SHOWN_PER_S:
            until = min(until, math.floor(self._time_s) + 1.0)
        filter_state = est.filter_state
        if (until <= next_tick_s or self._last_tick_s is None or filter_state[3] is None or not self.mission.quiet
                or est.source == ALPHA_BETA):
            return None
        tracking = st.armed
        if tracking and (g.plan is None or not (
                st.mode == Mode.GUIDED
                or st.mode == Mode.ALT_HOLD and self.pilot_reference is None and self._pilot_climb_rate_mps() == 0.0
                or st.mode == Mode.AUTO and not g.arrived and self.mission.awaiting_arrival
                or st.mode == Mode.SURFACE and not g.arrived)):
            return None
        bat = self.battery
        state = np.array((self._last_tick_s, st.thrust_n, *filter_state[:6], bat.energy_j, bat.consumed_mah,
                          bat.current_a, bat.voltage_v, st.z_d_m, st.v_d_mps, st.a_d_mps2, st.s_mps, st.pressure_pa,
                          *filter_state[6:], *self.smc_integral))
        key = (self.params.version, g.plan, g.arrived, tracking, est.source)
        if self._quiet_settings[0] != key:
            ctrl = self.controller
            settings = np.array((*est.filter_settings(), self.params.values["BATT_CAPACITY"], bat.cells,
                                 float(tracking), g.plan.t_end if tracking and not g.arrived else math.inf,
                                 g.target_depth_m, self.config.arrival_tolerance_m,
                                 ctrl.phi if ctrl.switch == "sat" else math.inf))
            self._quiet_settings = key, settings
        settings, design = self._quiet_settings[1], self._design
        tasks_due, task_periods = self.scheduler.deadlines()
        return QuietWindow(until, state, settings, g.plan.table if tracking else _NO_PLAN, design, bat.power.table,
                           np.array(tasks_due), np.array(task_periods))

    def absorb_span(self, window: QuietWindow, first_tick_s: Callable[[float], float],
                    checkpoints: np.ndarray) -> int | None:
        """Take back the state of a quiet_window after fast_tick ran at least one of its ticks: what tick()
        would have left after the last of them. first_tick_s(t) is the time (s) of the shell's first tick at or
        after t: not streaming, the stream deadlines the ticks passed advance as at those ticks.

        checkpoints (fast_tick's rows, in order) are the ticks at which the scheduled tasks were due: they
        run here, on each row. Should they act at one (a failsafe: anything announced, the mode, arming, plan
        or stick changed), that tick is finished as tick() would have and its index returned: the ticks
        after it are void. None: the whole span stands."""
        st, g = self.state, self.guidance
        for j, row in enumerate(checkpoints):
            t = self._take_span_state(row, first_tick_s, through_t=False)
            before = (len(self._events), len(self._outgoing), st.armed, st.mode, g.plan, st.pilot_z,
                      self.pilot_reference)
            self.scheduler.run_due(t)
            if (len(self._events), len(self._outgoing), st.armed, st.mode, g.plan, st.pilot_z,
                    self.pilot_reference) != before:
                reading = SensorReading(t, st.pressure_pa, st.temperature_c, st.velocity_mps)
                for task in self._after_scheduled:
                    task(reading)
                return j
        self._take_span_state(window.state, first_tick_s, through_t=True)
        return None

    def _take_span_state(self, row: np.ndarray, first_tick_s: Callable[[float], float], through_t: bool) -> float:
        """The firmware's state from a fast_tick row, at the row's tick time (returned, s); not streaming, the
        stream deadlines of the ticks before it (through_t: and of it) advanced as those ticks would have."""
        (t, thrust, depth, velocity, accel, est_t, smoothing_dt, smoothing, energy, consumed, current, voltage, z_d,
         v_d, a_d, s, pressure, correction, sample_t, integral, integral_t) = row.tolist()
        st, bat = self.state, self.battery
        self._time_s = self._last_tick_s = t
        self._roll_refusal_second()
        self.estimator.filter_state = depth, velocity, accel, est_t, smoothing_dt, smoothing, correction, sample_t
        st.time_s, st.depth_m, st.velocity_mps, st.accel_mps2, st.pressure_pa = t, depth, velocity, accel, pressure
        st.depth_healthy, st.leak = True, False
        bat.energy_j, bat.consumed_mah, bat.current_a, bat.voltage_v = energy, consumed, current, voltage
        st.energy_j, st.consumed_mah, st.current_a, st.voltage_v = energy, consumed, current, voltage
        st.thrust_n = self._thrust_cmd_n = thrust
        if st.armed:
            st.z_d_m, st.v_d_mps, st.a_d_mps2, st.s_mps = z_d, v_d, a_d, s
            self.smc_integral = integral, integral_t
        self.smc_watch.reset()
        streams = self.streams
        while not self.streaming and streams.next_due_s <= t:
            tick_s = first_tick_s(streams.next_due_s)
            if tick_s == t and not through_t:
                break
            streams.due(tick_s)
        return t

    def drain_outgoing(self) -> list[tuple[object, int | None]]:
        """Messages to send since the last call: (message, link) or (message, None) for every link."""
        out, self._outgoing = self._outgoing, []
        return out

    def drain_events(self) -> list[dict]:
        """Structured events since the last call (mode, arm, disarm, plan, arrival, refusal, failsafe, ...)."""
        out, self._events = self._events, []
        return out

    def snapshot(self) -> dict:
        """The latest telemetry as plain values (SI units, mode by ArduSub name)."""
        st = self.state
        return {
            "time_s": st.time_s, "depth_m": st.depth_m, "velocity_mps": st.velocity_mps,
            "accel_mps2": st.accel_mps2, "thrust_n": st.thrust_n, "z_d_m": st.z_d_m, "v_d_mps": st.v_d_mps,
            "a_d_mps2": st.a_d_mps2, "s_mps": st.s_mps, "mode": st.mode.name, "armed": st.armed,
            "target_depth_m": st.target_depth_m, "energy_j": st.energy_j,
            "battery_remaining_pct": st.remaining_pct, "battery_voltage_v": st.voltage_v,
            "failsafe": sorted(self.failsafes.active),
        }

    def param_values(self) -> dict[str, float]:
        """Every parameter, by name."""
        return dict(self.params.values)

    def params_version(self) -> int:
        """A number that changes whenever a parameter value does (so readers re-read param_values() only then)."""
        return self.params.version

    def drain_changed_params(self) -> dict[str, float]:
        """Parameters set by PARAM_SET since the last call, to persist."""
        return self.params.drain_changed()

    @property
    def active_plan(self) -> Trajectory | None:
        """The trajectory being tracked (None when no depth goal is flown)."""
        return self.guidance.plan

    def mission_items(self) -> list[dict]:
        """The stored mission as plain dicts, to persist and pass back as stored_mission."""
        return self.mission.items()

    # ---- announcements -----------------------------------------------------------------------------------

    def _announce(self, kind: str, text: str, severity: str = "INFO", **fields) -> None:
        """A STATUSTEXT to every link and the matching event."""
        raw = text.encode("ascii", "replace")[:STATUSTEXT_LEN]
        self._outgoing.append((mavlink2.MAVLink_statustext_message(_SEVERITY[severity], raw), None))
        self._event(kind, raw.decode(), severity, **fields)

    def _event(self, kind: str, text: str, severity: str = "INFO", **fields) -> None:
        """An event only (its STATUSTEXT, if any, is sent by whoever made it)."""
        self._events.append({"type": kind, "time_s": self._time_s, "text": text, "severity": severity, **fields})

    def _refuse(self, text: str, **fields) -> None:
        """Announce a refusal; past REFUSALS_SHOWN_PER_S in one simulated second they are only counted."""
        self._roll_refusal_second()
        self._refusals_this_second += 1
        if self._refusals_this_second <= REFUSALS_SHOWN_PER_S:
            self._announce("refusal", text, "WARNING", **fields)

    def _roll_refusal_second(self) -> None:
        """On a new simulated second, say how many refusals of the last one were not shown."""
        second = math.floor(self._time_s)
        if second == self._refusal_second:
            return
        hidden = self._refusals_this_second - REFUSALS_SHOWN_PER_S
        if hidden > 0:
            self._announce("refusal", f"{hidden} more requests refused in the last second", "WARNING", hidden=hidden)
        self._refusal_second, self._refusals_this_second = second, 0

    # ---- parameters and derived models -------------------------------------------------------------------

    def _rebuild_models(self) -> None:
        p = self.params
        self.vehicle, self.thrust, self.controller, self.planner = p.vehicle(), p.thrust(), p.controller(), p.planner()
        self.state.thrust_min_n, self.state.thrust_max_n = self.thrust.min_n, self.thrust.max_n
        st = self.state
        st.rangefinder = p.values["RNGFND1_TYPE"] == RNGFND_TYPE_MAVLINK
        st.range_min_m, st.range_max_m = p.values["RNGFND1_MIN_CM"] / 100.0, p.values["RNGFND1_MAX_CM"] / 100.0
        self._design = smc_design(self.vehicle, self.controller, self.thrust)  # the row smc_law reads
        self.state.remaining_pct = self.battery.remaining_pct(p.values["BATT_CAPACITY"])

    def _depth_sensor(self) -> DepthSensorConfig:
        """The hydrostatics of the pressure-to-depth conversion: the configured ones at BARO_SPEC_GRAV's density
        (the simulated water is not changed, only what the firmware assumes, as on a real vehicle)."""
        gravity = self.params.values["BARO_SPEC_GRAV"]
        if gravity == self.params.specs["BARO_SPEC_GRAV"].default:
            return self.config.depth_sensor         # exactly the simulated sensor's hydrostatics
        return replace(self.config.depth_sensor, water_density_kgm3=gravity * FRESH_WATER_KGM3)

    def _param_changed(self, name: str, now_s: float) -> None:
        if name.startswith(_CONFIG_PREFIXES) or name == "BATT_CAPACITY":
            self._rebuild_models()
            self.mission.set_max_depth(self.planner.max_depth_m)
        elif name.startswith("SR0_"):
            self.streams.set_group_rate(name[4:], self.params.values[name], now_s)
        elif name == "BARO_SPEC_GRAV":
            self.estimator.cfg = self._depth_sensor()

    # ---- modes, arming -----------------------------------------------------------------------------------

    def _set_mode(self, mode: Mode | None, reason: str) -> str | None:
        """Enter a mode as ArduSub's Sub::set_mode does; returns why not, or None on success."""
        st = self.state
        if mode is None:
            return "No such mode"
        if mode not in SUPPORTED:
            return f"Mode {mode.name} not available"
        if mode == st.mode:
            return None
        if mode in DEPTH_CONTROLLED and not st.depth_healthy:
            return "Depth sensor error"
        if mode == Mode.AUTO and not self.mission.has_mission():
            return "No mission"
        if st.mode == Mode.AUTO:
            self.mission.leave_auto()
        st.mode = mode
        self._announce("mode", f"Mode {mode.name}", "INFO", mode=mode.name, reason=reason)
        self._enter_mode(self._time_s)
        return None

    def _enter_mode(self, t: float) -> None:
        """Initialise the mode (firmware_sim.flight.flight_modes), the integral surface afresh; disarmed nothing is flown."""
        self.smc_integral = (0.0, math.nan)
        if self.state.armed:
            FLIGHT_MODES[self.state.mode].enter(self, t)
        else:
            self._clear_plan()

    def _hold_depth(self) -> float:
        return min(max(self.estimator.depth_m, 0.0), self.planner.max_depth_m)

    def _mode_or_refuse(self, mode: Mode | None, reason: str) -> int:
        problem = self._set_mode(mode, reason)
        if problem is None:
            return mavlink2.MAV_RESULT_ACCEPTED
        self._refuse(f"Flight mode change failed: {problem}")
        return mavlink2.MAV_RESULT_FAILED

    def _arm(self, force: bool) -> int:
        st = self.state
        if st.armed:
            return mavlink2.MAV_RESULT_ACCEPTED
        problem = None if force else self._prearm_problem()
        if problem is not None:
            self._refuse(problem)
            return mavlink2.MAV_RESULT_FAILED
        st.armed = True
        self._announce("arm", "Arming motors", "INFO", forced=force)
        self._enter_mode(self._time_s)
        return mavlink2.MAV_RESULT_ACCEPTED

    def _prearm_problem(self) -> str | None:
        """The first failing pre-arm check ARMING_CHECK enables, as its STATUSTEXT (AP_Arming_Sub); None when
        arming may go ahead."""
        if self._arming_check(ARMING_CHECK_BARO) and not self.state.depth_healthy:
            return "PreArm: Depth sensor error"
        if self._arming_check(ARMING_CHECK_BATTERY) and self.state.battery_failsafe:
            return "PreArm: Battery failsafe"
        return None

    def _arming_check(self, bit: int) -> bool:
        """ARMING_CHECK enables this pre-arm check: its bit or 1 (all) set, as AP_Arming::check_enabled."""
        return bool(int(self.params.values["ARMING_CHECK"]) & (ARMING_CHECK_ALL | bit))

    def _disarm(self, reason: str) -> None:
        st = self.state
        if not st.armed:
            return
        st.armed = False
        self._clear_plan()
        if st.mode == Mode.AUTO:
            self.mission.leave_auto()
        self._announce("disarm", f"Disarming motors ({reason})", "INFO", reason=reason)

    # ---- guidance ----------------------------------------------------------------------------------------

    def _clear_plan(self) -> None:
        st = self.state
        self.guidance.clear()
        self.pilot_reference = None
        self.smc_integral = (0.0, math.nan)
        st.z_d_m, st.v_d_mps, st.a_d_mps2, st.s_mps, st.target_depth_m = math.nan, 0.0, 0.0, 0.0, math.nan

    def _goal_problem(self, depth_m: float) -> str | None:
        """Why a depth goal (m) is refused, or None: disarmed, not finite, above the surface, too deep."""
        if not self.state.armed:
            return "disarmed"
        if not math.isfinite(depth_m):
            return "not a finite depth"
        if depth_m < 0.0:
            return f"{depth_m:g} m is above the surface"
        if depth_m > self.planner.max_depth_m:
            return f"{depth_m:g} m is deeper than FS_DEPTH_MAX {self.planner.max_depth_m:g} m"
        if not self.state.depth_healthy:
            return "depth sensor error"
        return None

    def _request_goal(self, depth_m: float, source: str) -> int:
        """A depth goal from a ground station: plan it, or refuse it (STATUSTEXT) changing nothing."""
        problem = self._goal_problem(depth_m)
        g = self.guidance
        if problem is None and g.plan is not None and abs(depth_m - g.target_depth_m) < SAME_GOAL_M:
            return mavlink2.MAV_RESULT_ACCEPTED      # a repeated target (streamed by some GCSs) is not a new goal
        if problem is None:
            problem = self._plan_goal(depth_m, self._time_s, source)
        if problem is not None:
            self._refuse(f"Depth goal refused: {problem}", source=source, depth_m=depth_m)
            return mavlink2.MAV_RESULT_DENIED
        return mavlink2.MAV_RESULT_ACCEPTED

    def _plan_goal(self, depth_m: float, t: float, source: str, moved: bool = False) -> str | None:
        """Plan from the reference (while a plan is active) or the estimate to depth_m; None or why not.

        moved: the goal moved rather than a new one set (SURFTRAK following the seafloor, where ArduSub moves
        its terrain offset under the same target): the integral, and an arrival made, are kept, and the plan
        is an event only, no STATUSTEXT."""
        try:
            traj = self.guidance.replan(depth_m, t, self.estimator.depth_m, self.estimator.velocity_mps,
                                        self.vehicle, self.thrust, self.planner, keep_arrival=moved)
        except PlanError as exc:
            return str(exc)
        self.pilot_reference = None
        if not moved:
            self.smc_integral = (0.0, math.nan)  # a new plan starts the integral surface afresh
        depth_m = self.state.target_depth_m = self.guidance.target_depth_m
        duration = traj.t_end - t
        text = (f"Hold {depth_m:.2f} m" if traj.plan == "hold"
                else f"Plan {depth_m:.2f} m: arrive in {duration:.1f} s at t={traj.t_end:.1f}")
        fields = dict(plan=traj.to_dict(), energy_j=plan_energy_j(traj, self.config.power), source=source,
                      target_depth_m=depth_m, arrival_s=traj.t_end)
        (self._event if moved else self._announce)("plan", text, "INFO", **fields)
        return None

    def _check_arrival(self, t: float) -> None:
        """Announce the arrival at a planned goal (once: within arrival_tolerance_m after the planned time)."""
        st, g = self.state, self.guidance
        if g.check_arrival(t, st.depth_m, self.config.arrival_tolerance_m) and g.plan.plan != "hold":
            late = t - g.plan.t_end
            self._announce("arrival", f"Arrived at {st.depth_m:.2f} m ({late:+.1f} s vs plan)", "INFO",
                           depth_m=st.depth_m, target_depth_m=g.target_depth_m, planned_arrival_s=g.plan.t_end)

    def _run_mission(self, t: float) -> None:
        command = self.mission.update(t, self.state.depth_m, self.guidance.arrived)
        if command is None:
            return
        if command.kind in ("goto", "hold", "surface"):
            depth = 0.0 if command.kind == "surface" else command.depth_m
            problem = self._goal_problem(depth) or self._plan_goal(depth, t, "mission")
            if problem is not None:
                self._refuse(f"Mission goal refused: {problem}")
                self._set_mode(Mode.ALT_HOLD, "mission goal refused")
        elif command.kind == "done":
            self._set_mode(Mode.ALT_HOLD, "mission complete")

    def _track(self, t: float) -> float:
        """Thrust U (N) of the SMC (Eq. 44) on the plan's reference at t; a hold where the vehicle is when no
        plan is flown."""
        if self.guidance.plan is None:
            self._plan_goal(self._hold_depth(), t, "hold")
        z_d, v_d, a_d = self.guidance.tick_reference(t)
        return self._smc(t, z_d, v_d, a_d)

    def _smc(self, t: float, z_d: float, v_d: float, a_d: float) -> float:
        """Thrust U (N) of the SMC (Eq. 44) on the reference (z_d m, v_d m/s, a_d m/s^2), watched for saturation;
        the integral surface's int(e) grows by this tick's error over the time since it last grew."""
        st = self.state
        integral, since = self.smc_integral
        integral = smc_integrate(integral, st.depth_m - z_d, 0.0 if math.isnan(since) else t - since, self._design)
        self.smc_integral = integral, t
        u, s, _ = smc_law(st.depth_m, st.velocity_mps, z_d, v_d, a_d, integral, self._design)
        u, s = float(u), float(s)
        st.z_d_m, st.v_d_mps, st.a_d_mps2, st.s_mps = z_d, v_d, a_d, s
        for text in self.smc_watch.update(t, u, s, self.thrust, self.controller):
            self._announce("statustext", text, "WARNING", s_mps=s, thrust_n=u)
        return u

    def _pilot_climb_rate_mps(self) -> float:
        """The depth rate (m/s, + down) the throttle stick asks, as Sub::get_pilot_desired_climb_rate: 0 within
        THR_DZ of neutral (MANUAL_CONTROL z 500 is PWM 1500, 0.8 PWM a unit), then linear to PILOT_SPEED_UP
        (PILOT_SPEED_DN, or UP when 0) at full stick, within 90 % of the speed the thrust bounds can hold
        against the drag (C^ v|v| = U - N^), so the reference never runs away from the vehicle."""
        p, z = self.params.values, self.state.pilot_z
        top = 500.0 + p["THR_DZ"] / 0.8
        bottom = 500.0 - p["THR_DZ"] / 0.8
        veh, thr = self.vehicle, self.thrust
        if z > top:
            reach = math.sqrt(max(veh.N - thr.min_n, 0.0) / veh.C)
            return -min(p["PILOT_SPEED_UP"] / 100.0 * (z - top) / (1000.0 - top), PILOT_REACH * reach)
        if z < bottom:
            speed_dn = p["PILOT_SPEED_DN"] or p["PILOT_SPEED_UP"]
            reach = math.sqrt(max(thr.max_n - veh.N, 0.0) / veh.C)
            return min(speed_dn / 100.0 * (bottom - z) / bottom, PILOT_REACH * reach)
        return 0.0

    def _fly_pilot_rate(self, t: float, rate_mps: float) -> float:
        """Thrust U (N) tracking a reference whose rate moves to rate_mps at PILOT_ACCEL_Z (ArduSub's
        set_pos_target_U_from_climb_rate); once it has stopped with the stick let go, it is held (a hold plan)."""
        ref = self.pilot_reference
        if ref is None:
            if self.guidance.plan is not None:
                z_d, v_d, _ = self.guidance.tick_reference(t)
            else:
                z_d, v_d = self.estimator.depth_m, self.estimator.velocity_mps
            self._clear_plan()
            ref = self.pilot_reference = [t, z_d, v_d]
        dt = t - ref[0]
        step = self.params.values["PILOT_ACCEL_Z"] / 100.0 * dt
        v_d = ref[2] + min(max(rate_mps - ref[2], -step), step)
        z_d = min(max(ref[1] + 0.5 * (ref[2] + v_d) * dt, 0.0), self.planner.max_depth_m)
        a_d = (v_d - ref[2]) / dt if dt > 0.0 else 0.0
        ref[:] = t, z_d, v_d
        if rate_mps == 0.0 and v_d == 0.0:
            self.pilot_reference = None
            self._plan_goal(z_d, t, "hold")
            return self._track(t)
        return self._smc(t, z_d, v_d, a_d)

    def _pilot_thrust(self) -> float:
        """MANUAL_CONTROL z (0..1000, 500 neutral, above climbs as in ArduSub) over the thrust bounds."""
        z = self.state.pilot_z
        if z >= 500:
            return (z - 500) / 500.0 * self.thrust.min_n
        return (500 - z) / 500.0 * self.thrust.max_n

    # ---- failsafes ---------------------------------------------------------------------------------------

    def _failsafe_checks(self, t: float) -> None:
        st, x = self.state, self._fs_inputs
        capacity = self.params.values["BATT_CAPACITY"]
        x.now_s, x.armed, x.depth_m, x.depth_healthy = t, st.armed, st.depth_m, st.depth_healthy
        x.leak = st.leak and self.params.values["LEAK1_PIN"] != -1   # no detector connected, no leak seen
        x.remaining_mah = capacity - self.battery.consumed_mah
        x.voltage_v, x.consumed_mah = self.battery.voltage_v, self.battery.consumed_mah
        for trip in self.failsafes.check(x, self.params.values):
            self._apply_failsafe(trip)
        st.critical = bool(self.failsafes.active)
        st.battery_failsafe = bool({"battery_low", "battery_critical"} & self.failsafes.active)
        st.remaining_pct = self.battery.remaining_pct(capacity)

    def _one_hz_loop(self, t: float) -> None:
        st = self.state
        st.prearm_ok = self._prearm_problem() is None
        st.prearm_enabled = int(self.params.values["ARMING_CHECK"]) != 0

    def _apply_failsafe(self, trip: Trip) -> None:
        kind = "statustext" if trip.kind.endswith("_warning") else "failsafe"
        self._announce(kind, trip.text, trip.severity, failsafe=trip.kind, action=trip.action)
        if trip.action == fs.DISARM:
            self._disarm(f"{trip.kind} failsafe")
        elif trip.action in (fs.HOLD, fs.SURFACE):
            mode = Mode.ALT_HOLD if trip.action == fs.HOLD else Mode.SURFACE
            problem = self._set_mode(mode, f"{trip.kind} failsafe")
            if problem is not None and trip.disarm_if_refused:
                self._disarm(f"{trip.kind} failsafe, {mode.name} failed")
            elif problem is not None:
                self._refuse(f"Flight mode change failed: {problem}")
        elif trip.action == fs.NEUTRAL:
            self.state.pilot_z = 500
        elif trip.action == fs.MANUAL and self.state.mode in DEPTH_CONTROLLED:
            self._set_mode(Mode.MANUAL, "bad depth")

    # ---- missions ----------------------------------------------------------------------------------------

    def _refresh_mission_state(self) -> None:
        st = self.state
        st.mission_seq, st.mission_total, st.mission_state = self.mission.current()
