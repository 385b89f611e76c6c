"""The autopilot: an ArduSub-compatible MAVLink vehicle flying the depth axis with the EET planner and the SMC, or
with ArduSub's own depth controller (firmware_sim.flight.depth_control).

Pure logic: time comes in with every call (simulated seconds), messages come in as pymavlink objects and
go out as pymavlink objects for the transport to pack. Behaviour follows ArduSub (GCS_MAVLink_Sub.cpp,
mode_*.cpp, failsafe.cpp, GCS_Common.cpp); docs/sitl.md, Looking like ArduSub, has the conventions.

The Autopilot owns the vehicle state and composes the rest, as ArduSub's Sub does: tick() runs the fast loop
of firmware_sim.vehicle.scheduler's table, whose slower tasks (failsafes, pre-arm checks) run at their rates;
its GCS handler (firmware_sim.gcs.handlers) answers MAVLink through the Vehicle protocol; its mode objects
(firmware_sim.flight) fly through the ModeHost protocol; its spans (firmware_sim.flight.spans) hand quiet
ticks to a compiled shell. Everything it says goes through one Outbox.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.control.energy import plan_energy_j
from firmware_sim.control.guidance import Guidance
from firmware_sim.control.smc import smc_design, smc_integrate, smc_law
from firmware_sim.control.smc_watch import SmcWatch
from firmware_sim.control.trajectory import Trajectory
from firmware_sim.errors import PlanError, UvsitlError
from firmware_sim.estimation.battery import Battery
from firmware_sim.estimation.depth_estimate import DepthEstimator, DepthSensorConfig
from firmware_sim.estimation.ekf_status import ekf_status
from firmware_sim.estimation.rangefinder import RNGFND_TYPE_MAVLINK, RangeFilter, filter_range, in_range
from firmware_sim.flight.depth_control import depth_control
from firmware_sim.flight.flight_modes import FlightMode
from firmware_sim.flight.registry import flight_modes
from firmware_sim.flight.spans import QuietWindow, Spans
from firmware_sim.gcs.handlers import GcsMavlink
from firmware_sim.gcs.mission_link import MissionLink
from firmware_sim.gcs.telemetry import BUILDERS
from firmware_sim.vehicle.arming import prearm_problem
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.vehicle.failsafe import FailsafeInputs, FailsafeMonitor
from firmware_sim.vehicle.failsafe_response import apply_failsafe, fill_inputs
from firmware_sim.vehicle.modes import Mode, entry_problem, mode_name
from firmware_sim.vehicle.outbox import STATUSTEXT_LEN, Outbox
from firmware_sim.vehicle.params import FRESH_WATER_KGM3, ParamTable, param_specs
from firmware_sim.vehicle.position import place
from firmware_sim.vehicle.readings import BoardBarometer, SensorReading
from firmware_sim.vehicle.scheduler import FAST_LOOP, SLOW_TASKS, Scheduler
from firmware_sim.vehicle.state import VehicleState

SAME_GOAL_M = 1e-3               # a goal this close to the current one is the same goal
_CONFIG_PREFIXES = ("SMC_", "EET_", "THR_", "VEH_", "FS_DEPTH_MAX", "RNGFND1_")
_BATTERY_FAILSAFES = frozenset({"battery_low", "battery_critical"})


class Autopilot:
    """One vehicle's firmware. See the module docstring and the interface contract (docs/sitl.md)."""

    def __init__(self, config: FirmwareConfig, stored_params: dict[str, float] | None = None,
                 stored_mission: list[dict] | None = None, board_barometer: BoardBarometer | None = None) -> None:
        """board_barometer: the board's barometer in the enclosure (None: one that reads the surface's pressure and
        the water's temperature, an enclosure that never warms); read when the streams or failsafes need it, so
        a run reads it at the same times whichever of its ticks ran compiled."""
        self.config, self.sysid = config, config.sysid
        self.outbox = Outbox()
        self.params = ParamTable(param_specs(config))
        self.state = VehicleState(thrusters=config.power.thrusters, motor_dead_band_us=config.motor_dead_band_us)
        place(self.state, config.position)
        still = (config.depth_sensor.surface_pressure_pa, self.state.enclosure_c)
        self.board_barometer = board_barometer or (lambda time_s: still)
        self.restore_problems = self.params.restore(stored_params or {})   # for the shell to log too
        for problem in self.restore_problems:
            self.outbox.announce("statustext", f"Param ignored: {problem}", "WARNING")
        self.battery = Battery(config.power, config.battery_cells)
        self._rebuild_models()
        self.estimator = DepthEstimator(self._depth_sensor())
        self.failsafes, self._fs_inputs = FailsafeMonitor(), FailsafeInputs()
        self.scheduler = Scheduler(SLOW_TASKS, [getattr(self, task.method) for task in SLOW_TASKS])
        self._fast_loop = [getattr(self, task.method) for task in FAST_LOOP]
        self._after_scheduled = self._fast_loop[[task.method for task in FAST_LOOP].index("_run_scheduled") + 1:]
        st = self.state
        home = (st.lat_e7, st.lon_e7, st.home_alt_m) if st.has_position else (0, 0, 0.0)
        try:
            self.mission = MissionLink(stored_mission, self.planner.max_depth_m, self.outbox.event, home)
        except UvsitlError as exc:
            self.mission = MissionLink(None, self.planner.max_depth_m, self.outbox.event, home)
            self.outbox.announce("statustext", f"Stored mission ignored: {exc}"[:STATUSTEXT_LEN], "WARNING")
        self.gcs = GcsMavlink(self, self.state, self.params, self.mission, self.outbox)
        self.streams = self.gcs.streams
        self.guidance = Guidance()
        self.modes = flight_modes()
        self.depth_control = depth_control(config, self.params)   # what the modes' depth goals fly through
        self.previous_mode = self.state.mode   # Sub::prev_control_mode, which MOTOR_DETECT returns to
        self.spans = Spans(self)
        self.thrust_cmd_n = 0.0
        self.smc_integral = (0.0, math.nan)  # int(e) (m s) of the integral surface and when it last grew (s)
        self.range_filter: RangeFilter | None = None   # the good ranges low-passed, which SURFTRAK follows
        self.smc_watch = SmcWatch()
        self.last_tick_s: float | None = None
        self.streaming = True  # False: nothing receives the streams, so they are not built (ArduPilot sends
                               # only on active channels); their deadlines still run, so a station gets them in phase
        for msg_id in (mavlink2.MAVLINK_MSG_ID_HOME_POSITION, mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN):
            for msg in BUILDERS[msg_id](self.state):  # home is set at boot where there is a position
                self.outbox.send(msg)

    # ---- the contract ------------------------------------------------------------------------------------

    def tick(self, reading: SensorReading) -> float:
        """One autopilot cycle at reading.time_s: the fast loop of scheduler.FAST_LOOP; returns thrust U (N)."""
        for task in self._fast_loop:
            task(reading)
        return self.state.thrust_n

    def handle_message(self, msg, link: int, now_s: float) -> list:
        """Handle one received message at now_s (s); returns the replies for the link it came from."""
        self.spans.forget()
        return self.gcs.handle_message(msg, link, now_s)

    def quiet_window(self, next_tick_s: float) -> QuietWindow | None:
        """The coming ticks a compiled shell may fly (firmware_sim.flight.spans.Spans.quiet_window)."""
        return self.spans.quiet_window(next_tick_s)

    def absorb_span(self, window: QuietWindow, first_tick_s: Callable[[float], float],
                    checkpoints: np.ndarray) -> int | None:
        """The state back after a compiled span (firmware_sim.flight.spans.Spans.absorb_span)."""
        return self.spans.absorb_span(window, first_tick_s, checkpoints)

    def drain_outgoing(self) -> list[tuple[object, int | None]]:
        """Messages to send since the last call: (message, link) or (message, None) for every link."""
        return self.outbox.drain_messages()

    def drain_events(self) -> list[dict]:
        """Structured events since the last call (mode, arm, disarm, plan, arrival, refusal, failsafe, ...)."""
        return self.outbox.drain_events()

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

    # ---- the fast loop (scheduler.FAST_LOOP) ----------------------------------------------------------------

    def _read_sensors(self, reading: SensorReading) -> None:
        """The battery's draw since the last tick, and depth and climb rate from the pressure sensor and the
        accelerometer; while the pressure sensor is out (unhealthy) the estimate dead-reckons on a healthy
        accelerometer (DepthEstimator.hold) and the depth-holding modes see the sensor unhealthy."""
        t = reading.time_s
        st = self.state
        if self.last_tick_s is not None and t > self.last_tick_s:
            self.battery.drain(st.thrust_n, t - self.last_tick_s, self.params.values["BATT_CAPACITY"])
        self.last_tick_s = self.outbox.now_s = t
        self.outbox.roll_second()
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
            self.thrust_cmd_n = 0.0
            return
        self.modes[st.mode].navigate(self, t)
        self.thrust_cmd_n = self.modes[st.mode].thrust(self, t) if st.armed else 0.0  # a mode may disarm

    def _motors_output(self, reading: SensorReading) -> None:
        st, bat = self.state, self.battery
        st.thrust_n = self.thrust_cmd_n
        st.energy_j, st.consumed_mah, st.current_a, st.voltage_v = (bat.energy_j, bat.consumed_mah, bat.current_a,
                                                                    bat.voltage_v)

    def _update_send(self, reading: SensorReading) -> None:
        if self.streaming and self.streams.next_due_s <= reading.time_s:
            self._read_board(reading.time_s)       # SCALED_PRESSURE's, only when streams are built
        self.gcs.update_send(reading.time_s, self.streaming)

    def _read_board(self, t: float) -> None:
        """The board barometer's reading at t (s) into the state (SCALED_PRESSURE, FS_PRESS_*, FS_TEMP_*)."""
        self.state.enclosure_pa, self.state.enclosure_c = self.board_barometer(t)

    def flight_mode(self) -> FlightMode:
        """The mode in force (its object: the mode keeps state of its own)."""
        return self.modes[self.state.mode]

    def after_scheduled(self) -> Sequence[Callable[[SensorReading], None]]:
        """The fast-loop tasks after the scheduled ones: what finishes a tick at which a scheduled task acted."""
        return self._after_scheduled

    # ---- parameters and derived models -------------------------------------------------------------------

    def _rebuild_models(self) -> None:
        p, st = self.params, self.state
        self.vehicle, self.thrust, self.controller, self.planner = p.vehicle(), p.thrust(), p.controller(), p.planner()
        st.thrust_min_n, st.thrust_max_n = self.thrust.min_n, self.thrust.max_n
        st.rangefinder = p.values["RNGFND1_TYPE"] == RNGFND_TYPE_MAVLINK
        st.range_min_m, st.range_max_m = p.values["RNGFND1_MIN_CM"] / 100.0, p.values["RNGFND1_MAX_CM"] / 100.0
        self.design = smc_design(self.vehicle, self.controller, self.thrust)  # the row smc_law reads
        st.remaining_pct = self.battery.remaining_pct(p.values["BATT_CAPACITY"])

    def _depth_sensor(self) -> DepthSensorConfig:
        """The hydrostatics of the pressure-to-depth conversion: the configured ones at BARO_SPEC_GRAV's density
        (the simulated water is not changed, only what the firmware assumes, as on a real vehicle)."""
        gravity = self.params.values["BARO_SPEC_GRAV"]
        if gravity == self.params.specs["BARO_SPEC_GRAV"].default:
            return self.config.depth_sensor         # exactly the simulated sensor's hydrostatics
        return replace(self.config.depth_sensor, water_density_kgm3=gravity * FRESH_WATER_KGM3)

    # ---- what the GCS side asks (firmware_sim.gcs.vehicle_api.Vehicle) ------------------------------------

    def note_time(self, now_s: float) -> None:
        self.outbox.now_s = max(self.outbox.now_s, now_s)

    def param_changed(self, name: str, now_s: float) -> None:
        if name.startswith(_CONFIG_PREFIXES) or name == "BATT_CAPACITY":
            self._rebuild_models()
            self.mission.set_max_depth(self.planner.max_depth_m)
        elif name.startswith("SR0_"):
            self.streams.set_group_rate(name[4:], self.params.values[name], now_s)
        elif name == "BARO_SPEC_GRAV":
            self.estimator.cfg = self._depth_sensor()
        self.depth_control.params_changed(self.params)

    def set_mode(self, mode: Mode, reason: str) -> str | None:
        """Enter a mode as ArduSub's Sub::set_mode does, a refusal said as it says it (a WARNING), a change by an
        immediate HEARTBEAT (no text: the event has it); returns why not, or None on success."""
        st = self.state
        if mode == st.mode:
            return None
        problem = entry_problem(mode, st.mode, self.position_ok(), st.depth_healthy, self.mission.has_mission())
        if problem is not None:
            self.outbox.refuse(problem)
            return problem
        if st.mode == Mode.AUTO:
            self.mission.leave_auto()
        self.previous_mode, st.mode = st.mode, mode
        self.outbox.event("mode", f"Mode {mode_name(mode)}", "INFO", mode=mode.name, reason=reason)
        for msg in BUILDERS[mavlink2.MAVLINK_MSG_ID_HEARTBEAT](st):
            self.outbox.send(msg)
        self._enter_mode(self.outbox.now_s)
        return None

    def position_ok(self) -> bool:
        """Sub::position_ok: a horizontal position (the source's, known from boot) and no EKF failsafe standing."""
        return self.state.has_position and "ekf" not in self.failsafes.active

    def arm(self, force: bool) -> int:
        st = self.state
        if st.armed:
            return mavlink2.MAV_RESULT_ACCEPTED
        problem = None if force else prearm_problem(self.params.values["ARMING_CHECK"], st)
        if problem is not None:
            self.outbox.refuse(problem)
            return mavlink2.MAV_RESULT_FAILED
        st.armed = True
        self.outbox.announce("arm", "Arming motors", "INFO", forced=force)
        self._enter_mode(self.outbox.now_s)
        return mavlink2.MAV_RESULT_ACCEPTED

    def disarm(self, reason: str) -> None:
        st = self.state
        if not st.armed:
            return
        st.armed = False
        self.clear_plan()
        if st.mode == Mode.AUTO:
            self.mission.leave_auto()
        self.outbox.announce("disarm", "Disarming motors", "INFO", reason=reason)

    def goal_problem(self, depth_m: float) -> str | None:
        """Why a depth goal (m) could not be flown, or None: not finite, above the surface, too deep, no depth."""
        if not math.isfinite(depth_m):
            return "not a finite depth"
        if depth_m < 0.0:
            return f"{depth_m:g} m is above the surface"
        if depth_m > self.planner.max_depth_m:
            return f"{depth_m:g} m is deeper than FS_DEPTH_MAX {self.planner.max_depth_m:g} m"
        if not self.state.depth_healthy:
            return "depth sensor error"
        return None

    def request_goal(self, depth_m: float, source: str) -> int:
        """A depth goal from a ground station: plan it, or refuse it (STATUSTEXT) changing nothing."""
        problem = "disarmed" if not self.state.armed else self.goal_problem(depth_m)
        g = self.guidance
        if problem is None and g.plan is not None and abs(depth_m - g.target_depth_m) < SAME_GOAL_M:
            return mavlink2.MAV_RESULT_ACCEPTED      # a repeated target (streamed by some GCSs) is not a new goal
        if problem is None:
            problem = self.plan_goal(depth_m, self.outbox.now_s, source)
        if problem is not None:
            self.outbox.refuse(f"Depth goal refused: {problem}", source=source, depth_m=depth_m)
            return mavlink2.MAV_RESULT_DENIED
        return mavlink2.MAV_RESULT_ACCEPTED

    def gcs_heartbeat(self, now_s: float) -> None:
        self.failsafes.gcs_heartbeat(now_s)

    def pilot_input(self, now_s: float) -> None:
        self.failsafes.pilot_input(now_s)

    # ---- what the modes ask (firmware_sim.flight.mode_host.ModeHost) ---------------------------------------

    def _enter_mode(self, t: float) -> None:
        """Initialise the mode (its depth controller engaged first), the integral surface afresh; disarmed nothing
        is flown."""
        self.smc_integral = (0.0, math.nan)
        if self.state.armed:
            if self.flight_mode().controls_depth:
                self.depth_control.engage(self, t, self.flight_mode().pilot_limits)
            self.flight_mode().enter(self, t)
        else:
            self.clear_plan()

    def hold_depth(self) -> float:
        return min(max(self.estimator.depth_m, 0.0), self.planner.max_depth_m)

    def clear_plan(self) -> None:
        st = self.state
        self.guidance.clear()
        self.smc_integral = (0.0, math.nan)
        st.z_d_m, st.v_d_mps, st.a_d_mps2, st.s_mps, st.target_depth_m = math.nan, 0.0, 0.0, 0.0, math.nan

    def plan_goal(self, depth_m: float, t: float, source: str, moved: bool = False) -> str | None:
        """Plan from the reference (while a plan is active) or the estimate to depth_m; None or why not.

        moved: the goal moved rather than a new one set (SURFTRAK following the seafloor, where ArduSub moves
        its terrain offset under the same target): the integral, and an arrival made, are kept, and the plan
        is an event only, no STATUSTEXT."""
        try:
            traj = self.guidance.replan(depth_m, t, self.estimator.depth_m, self.estimator.velocity_mps,
                                        self.vehicle, self.thrust, self.planner, keep_arrival=moved)
        except PlanError as exc:
            return str(exc)
        if not moved:
            self.smc_integral = (0.0, math.nan)  # a new plan starts the integral surface afresh
        depth_m = self.state.target_depth_m = self.guidance.target_depth_m
        duration = traj.t_end - t
        text = (f"Hold {depth_m:.2f} m" if traj.plan == "hold"
                else f"Plan {depth_m:.2f} m: arrive in {duration:.1f} s at t={traj.t_end:.1f}")
        fields = dict(plan=traj.to_dict(), energy_j=plan_energy_j(traj, self.config.power), source=source,
                      target_depth_m=depth_m, arrival_s=traj.t_end)
        (self.outbox.event if moved else self.outbox.announce)("plan", text, "DEBUG", **fields)
        return None

    def check_arrival(self, t: float) -> None:
        """Announce the arrival at a planned goal (once: within arrival_tolerance_m after the planned time)."""
        st, g = self.state, self.guidance
        if g.check_arrival(t, st.depth_m, self.config.arrival_tolerance_m) and g.plan.plan != "hold":
            late = t - g.plan.t_end
            self.outbox.announce("arrival", f"Arrived at {st.depth_m:.2f} m ({late:+.1f} s vs plan)", "DEBUG",
                                 depth_m=st.depth_m, target_depth_m=g.target_depth_m, planned_arrival_s=g.plan.t_end)

    def run_mission(self, t: float) -> None:
        command = self.mission.update(t, self.hold_depth(), self.guidance.arrived)  # an alt-0 item: here
        if command is None:
            return
        if command.kind in ("goto", "hold", "surface"):
            depth = 0.0 if command.kind == "surface" else command.depth_m
            problem = self.goal_problem(depth) or self.plan_goal(depth, t, "mission")
            if problem is not None:
                self.outbox.refuse(f"Mission goal refused: {problem}")
                self.set_mode(Mode.ALT_HOLD, "mission goal refused")
        elif command.kind == "done":
            self.set_mode(Mode.ALT_HOLD, "mission complete")

    def track(self, t: float) -> float:
        return self.depth_control.track(self, t)

    def climb(self, t: float, rate_mps: float) -> float:
        return self.depth_control.climb(self, t, rate_mps)

    def smc(self, t: float, z_d: float, v_d: float, a_d: float) -> float:
        """Thrust U (N) of the SMC (Eq. 44) on the reference (z_d m, v_d m/s, a_d m/s^2), watched for saturation;
        the integral surface's int(e) grows by this tick's error over the time since it last grew."""
        st = self.state
        integral, since = self.smc_integral
        integral = smc_integrate(integral, st.depth_m - z_d, 0.0 if math.isnan(since) else t - since, self.design)
        self.smc_integral = integral, t
        u, s, _ = smc_law(st.depth_m, st.velocity_mps, z_d, v_d, a_d, integral, self.design)
        u, s = float(u), float(s)
        st.z_d_m, st.v_d_mps, st.a_d_mps2, st.s_mps = z_d, v_d, a_d, s
        for text in self.smc_watch.update(t, u, s, self.thrust, self.controller):
            self.outbox.announce("statustext", text, "DEBUG", s_mps=s, thrust_n=u)
        return u

    # ---- failsafes and pre-arm checks (scheduler.SLOW_TASKS) ---------------------------------------------------------

    def _failsafe_checks(self, t: float) -> None:
        """Sub's failsafe checks: the estimator's status (EKF_STATUS_REPORT, which FS_EKF_* watches) and the board's
        barometer read first, then every failsafe (firmware_sim.vehicle.failsafe) and its action."""
        self._read_board(t)
        st, est, p, active = self.state, self.estimator, self.params.values, self.failsafes.active
        st.ekf = ekf_status(est.initialised, est.residual_m(st.pressure_pa), est.cfg.noise_m, est.unfused_s(t),
                            st.has_position)
        fill_inputs(self._fs_inputs, t, st, p, self.battery)
        trips = self.failsafes.check(self._fs_inputs, p)
        st.critical = bool(active)     # before the actions: their heartbeat is CRITICAL already
        for trip in trips:
            apply_failsafe(self, trip)
        st.critical = bool(active)
        st.battery_failsafe = not _BATTERY_FAILSAFES.isdisjoint(active)
        st.remaining_pct = self.battery.remaining_pct(p["BATT_CAPACITY"])

    def _one_hz_loop(self, t: float) -> None:
        st = self.state
        st.prearm_ok = prearm_problem(self.params.values["ARMING_CHECK"], st) is None
        st.prearm_enabled = int(self.params.values["ARMING_CHECK"]) != 0
