"""Sliding-mode depth controller with bounded thrust (paper Eqs. 38-47)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from firmware_sim.model import ControllerConfig, ThrustConfig, VehicleModel


class SmcOutput(NamedTuple):
    """Thrust command U (N, clipped to the bounds), sliding variable s (m/s) and gain K (N).

    A NamedTuple: built every autopilot tick, where a frozen dataclass's construction costs more than the law.
    """

    thrust_n: np.ndarray | float
    s: np.ndarray | float
    gain_n: np.ndarray | float


def _clip(x: np.ndarray | float, lo: float, hi: float) -> np.ndarray | float:
    """Clip to [lo, hi]; plain float math for one vehicle, where numpy's per-call cost dominates."""
    return min(max(x, lo), hi) if isinstance(x, float) else np.clip(x, lo, hi)


def switching(x: np.ndarray | float, kind: str) -> np.ndarray | float:
    """sgn(x) (Eq. 45) or sat(x) (Eq. 47, x already divided by phi)."""
    if kind == "sign":
        return math.copysign(1.0, x) if isinstance(x, float) and x != 0.0 else np.sign(x)
    return _clip(x, -1.0, 1.0)


def smc_step(z: np.ndarray | float, v: np.ndarray | float, z_d: np.ndarray | float, v_d: np.ndarray | float,
             a_d: np.ndarray | float, vehicle: VehicleModel, ctrl: ControllerConfig,
             thrust: ThrustConfig) -> SmcOutput:
    """Thrust for measured depth z (m) and velocity v (m/s) tracking (z_d, v_d, a_d).

    s = e' + lambda e (Eq. 38); U = C^ v|v| + N^ + A^ a_d - lambda A^ (v - v_d) - K sw(s / phi) (Eq. 44),
    K = dC v^2 + dA |a_d - lambda (v - v_d)| + dN + d + eta A_max (Eq. 46), clipped to [min, max].
    Works on Python floats (fast path) and on numpy arrays (one row per vehicle).
    """
    ev = v - v_d
    s = ev + ctrl.lam * (z - z_d)
    a_max = vehicle.A + vehicle.dA
    gain = vehicle.dC * v * v + vehicle.dA * abs(a_d - ctrl.lam * ev) + vehicle.dN + vehicle.d + ctrl.eta * a_max
    u_hat = vehicle.C * v * abs(v) + vehicle.N + vehicle.A * a_d - ctrl.lam * vehicle.A * ev
    sw_arg = s if ctrl.switch == "sign" else s / ctrl.phi
    u = _clip(u_hat - gain * switching(sw_arg, ctrl.switch), thrust.min_n, thrust.max_n)
    return SmcOutput(u, s, gain)
