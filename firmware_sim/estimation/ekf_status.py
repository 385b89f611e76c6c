"""What the estimator knows, as ArduSub's EKF reports it (EKF_STATUS_REPORT, NavEKF3_core::send_status_report):
its solution flags and its innovation test ratios, which FS_EKF_* watch (Sub::failsafe_ekf_check).

The estimate is the depth axis (firmware_sim.estimation.depth_estimate): it knows the vertical position from the
pressure samples and the vertical velocity from them and the accelerometer; attitude is level and the heading
home's (the plant has neither). A position source adds the horizontal position, which never moves. EKF3's ratios
are innovations over their gates (1: at the gate); here:

- pos_vert: the last pressure sample's depth less the estimate, over 5 sigma of the sensor's noise (EKF3's
  EK3_HGT_I_GATE 500), or, with the sensor out, the dead reckoning's, whichever is larger;
- velocity: the time the estimate has run without a pressure sample over DEAD_RECKONING_S, the time the
  accelerometer alone is trusted with it (a 0.02 m/s^2 bias left uncorrected moves the depth 1 m in 10 s);
  about 0 while samples are fused (ArduSub without a GPS, which has no velocity sensor either, reports 0);
- compass, pos_horiz, terrain, airspeed: 0 (no compass, a horizontal position that never moves).

VELOCITY_VERT and POS_VERT_ABS are set while their ratio is under 1; without a position source CONST_POS_MODE
stands in for the horizontal position, as EKF3's constant-position mode (VELOCITY_HORIZ stays set, as there).
"""

from __future__ import annotations

from typing import NamedTuple

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

DEAD_RECKONING_S = 10.0
HEIGHT_GATE_SIGMAS = 5.0
MIN_NOISE_M = 1e-3      # m, the sigma of a sensor said to have no noise (the ideal one): a Bar30's 10 Pa step
_ALWAYS = mavlink2.EKF_ATTITUDE | mavlink2.EKF_VELOCITY_HORIZ
_WITH_POSITION = _ALWAYS | (mavlink2.EKF_POS_HORIZ_REL | mavlink2.EKF_POS_HORIZ_ABS | mavlink2.EKF_PRED_POS_HORIZ_REL
                            | mavlink2.EKF_PRED_POS_HORIZ_ABS)
_WITHOUT_POSITION = _ALWAYS | mavlink2.EKF_CONST_POS_MODE
_VELOCITY_VERT, _POS_VERT_ABS = mavlink2.EKF_VELOCITY_VERT, mavlink2.EKF_POS_VERT_ABS


class EkfStatus(NamedTuple):
    """EKF_STATUS_REPORT's flags (EKF_STATUS_FLAGS) and test ratios (1: at the gate)."""

    flags: int = mavlink2.EKF_UNINITIALIZED
    velocity: float = 0.0
    pos_horiz: float = 0.0
    pos_vert: float = 0.0
    compass: float = 0.0


def ekf_status(initialised: bool, residual_m: float, noise_m: float, unfused_s: float, has_position: bool) -> EkfStatus:
    """The status of an estimate (initialised: it has had a reading) whose depth is residual_m (m) off the last
    pressure sample, of a sensor with noise_m (m) of noise, that has run unfused_s (s) since its last fused
    sample; has_position: a horizontal position source is fitted."""
    if not initialised:
        return EkfStatus()
    velocity = max(unfused_s, 0.0) / DEAD_RECKONING_S
    pos_vert = max(abs(residual_m) / (HEIGHT_GATE_SIGMAS * max(noise_m, MIN_NOISE_M)), velocity)
    flags = _WITH_POSITION if has_position else _WITHOUT_POSITION
    if velocity < 1.0:
        flags |= _VELOCITY_VERT
    if pos_vert < 1.0:
        flags |= _POS_VERT_ABS
    return EkfStatus(flags, velocity, 0.0, pos_vert, 0.0)
