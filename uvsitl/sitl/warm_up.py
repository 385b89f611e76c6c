"""Loading the loop's numerical kernels before the loop runs, with a throwaway dive of a few ticks.

A kernel is loaded (on a first run compiled) at its first call, a pause of up to a second; inside the loop that
pause is simulated time caught up at many times the speedup afterwards, which starves ground stations of
heartbeats (a GCS failsafe).
"""

from __future__ import annotations

from math import inf

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.autopilot import Autopilot
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.gcs.handlers import MAGIC_FORCE_ARM
from firmware_sim.jit import announcing
from firmware_sim.vehicle.modes import Mode
from firmware_sim.vehicle.scheduler import FAST_LOOP_HZ
from uvsitl.sitl import fast_loop
from uvsitl.sitl.spans import NO_END_US, QUIET_CHECKPOINTS
from uvsitl.world.plant import PlantParams, integrate
from uvsitl.world.sensors import DepthSensor, DepthSensorModel
from uvsitl.world.timeline import first_tick_s

WARM_UP_TICKS = 8             # autopilot ticks of the throwaway dive that loads the kernels
GOAL_TICK = 2                 # the tick its depth goal is given at: the ticks before hold where the mode began
WARM_UP_TYPE_MASK = (mavlink2.POSITION_TARGET_TYPEMASK_X_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_Y_IGNORE
                     | mavlink2.POSITION_TARGET_TYPEMASK_VX_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_VY_IGNORE
                     | mavlink2.POSITION_TARGET_TYPEMASK_VZ_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_AX_IGNORE
                     | mavlink2.POSITION_TARGET_TYPEMASK_AY_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                     | mavlink2.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                     | mavlink2.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)  # a depth target alone, as ALT_HOLD takes it


@announcing()  # a first run's compile is reported once, with the time of all the loop's kernels
def warm_up(firmware: FirmwareConfig, sensor_model: DepthSensorModel, plant: PlantParams,
            spans: bool = False) -> Autopilot:
    """Load every numerical kernel the loop calls before the loop runs: a throwaway autopilot is armed,
    flown a few ticks over the plant holding where it began, then given a depth goal (ArduSub's controller: its
    hold by a climb rate of 0, then its shaping to a goal), then, for a loop that runs compiled spans
    (spans: unpaced), a few more as one span. It reads a sensor of its own (of sensor_model), leaving the loop's
    untouched. The goal is ALT_HOLD's (a depth alone), which needs no position source, so every vehicle warms up
    the same; with ArduSub's depth controller, the pilot's climb rate too, and the span disarmed (the stick still
    held, no tick is quiet; a span's kernel and its argument types are the same armed or not). Returns the
    throwaway autopilot."""
    ap = Autopilot(firmware)
    sensor = DepthSensor(sensor_model)
    *engage, goal = _dive_commands(ap.sysid, firmware.planner.max_depth_m)
    for msg in engage:
        ap.handle_message(msg, 0, 0.0)
    z_m = v_mps = a_mps2 = 0.0
    plant_state = plant.start_state()
    for k in range(WARM_UP_TICKS):
        t_s = k / FAST_LOOP_HZ
        if k == GOAL_TICK:   # after the mode's own hold has flown (ArduSub's controller: its hold, then its goal)
            ap.handle_message(goal, 0, t_s)
        if k == WARM_UP_TICKS // 2 and firmware.psc is not None:   # ArduSub's controller: the pilot's rate too
            stick = mavlink2.MAVLink_manual_control_message(ap.sysid, 0, 0, 0, 0, 0)   # full down
            stick.pack(mavlink2.MAVLink(None, firmware.failsafe.gcs_sysid, 0))        # from the pilot's station
            ap.handle_message(stick, 0, t_s)
        thrust_n = ap.tick(sensor.read(t_s, z_m, v_mps, a_mps2))
        z_m, v_mps, a_mps2 = integrate(t_s, z_m, v_mps, thrust_n, 1.0 / FAST_LOOP_HZ, 1, plant.row, plant_state)
    if firmware.psc is not None:
        ap.disarm("warm-up")   # flying the pilot's rate it has no quiet tick: the disarmed span loads the kernel
    window = ap.quiet_window(WARM_UP_TICKS / FAST_LOOP_HZ) if spans else None
    if window is not None:
        rate = int(FAST_LOOP_HZ)
        checkpoints = np.empty((QUIET_CHECKPOINTS, fast_loop.CHECKPOINT.size))
        ticks = fast_loop.Ticks(first=WARM_UP_TICKS, max_ticks=WARM_UP_TICKS, until_s=inf, last_us=NO_END_US,
                                ap_hz=rate, phys_hz=rate)
        start = fast_loop.Motion(done_steps=WARM_UP_TICKS, z_m=z_m, v_mps=v_mps, a_mps2=a_mps2)
        kept = fast_loop.fly_window(window, ticks, start, plant.row, plant_state, sensor, checkpoints)[-1]
        ap.absorb_span(window, lambda time_s: first_tick_s(time_s, rate), fast_loop.span_rows(checkpoints, kept))
    return ap


def _dive_commands(sysid: int, max_depth_m: float) -> tuple:
    """GUIDED, a forced arm, and a depth goal (at most 1 m, within max_depth_m): what the throwaway dive is told."""
    to = (sysid, mavlink2.MAV_COMP_ID_AUTOPILOT1)
    return (mavlink2.MAVLink_command_long_message(*to, mavlink2.MAV_CMD_DO_SET_MODE, 0,
                                                  mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.ALT_HOLD,
                                                  0, 0, 0, 0, 0),
            mavlink2.MAVLink_command_long_message(*to, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1,
                                                  MAGIC_FORCE_ARM, 0, 0, 0, 0, 0),
            mavlink2.MAVLink_set_position_target_global_int_message(
                0, *to, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, WARM_UP_TYPE_MASK, 0, 0,
                -min(1.0, max_depth_m / 2.0), 0, 0, 0, 0, 0, 0, 0, 0))
