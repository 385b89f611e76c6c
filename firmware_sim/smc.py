"""Sliding-mode depth controller with bounded thrust (paper Eqs. 38-47)."""

from __future__ import annotations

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


def smc_step(z: np.ndarray | float, v: np.ndarray | float, z_d: np.ndarray | float, v_d: np.ndarray | float,
             a_d: np.ndarray | float, vehicle: VehicleModel, ctrl: ControllerConfig,
             thrust: ThrustConfig) -> SmcOutput:
    """Thrust for measured depth z (m) and velocity v (m/s) tracking (z_d, v_d, a_d).

    s = e' + lambda e (Eq. 38); U = C^ v|v| + N^ + A^ a_d - lambda A^ (v - v_d) - K sw(s / phi) (Eq. 44),
    K = dC v^2 + dA |a_d - lambda (v - v_d)| + dN + d + eta A_max (Eq. 46), clipped to [min, max].
    Plain float math for one vehicle; when z or v is a numpy array (one element per vehicle; the
    reference may be shared floats or arrays too), SmcBatch does the batch.
    """
    if isinstance(z, np.ndarray) or isinstance(v, np.ndarray):
        shape = np.broadcast_shapes(*(np.shape(x) for x in (z, v, z_d, v_d, a_d)))
        return SmcBatch(vehicle, ctrl, thrust, shape).step(z, v, z_d, v_d, a_d)
    ev = v - v_d
    s = ev + ctrl.lam * (z - z_d)
    a_max = vehicle.A + vehicle.dA
    gain = vehicle.dC * v * v + vehicle.dA * abs(a_d - ctrl.lam * ev) + vehicle.dN + vehicle.d + ctrl.eta * a_max
    u_hat = vehicle.C * v * abs(v) + vehicle.N + vehicle.A * a_d - ctrl.lam * vehicle.A * ev
    if ctrl.switch == "sign":  # Eq. 45
        sw = 1.0 if s > 0.0 else -1.0 if s < 0.0 else s  # 0 at 0, and NaN stays NaN (as np.sign)
    else:  # Eq. 47
        sw = s / ctrl.phi
        sw = -1.0 if sw < -1.0 else 1.0 if sw > 1.0 else sw
    u = u_hat - gain * sw
    u = thrust.min_n if u < thrust.min_n else thrust.max_n if u > thrust.max_n else u  # NaN stays NaN
    return SmcOutput(u, s, gain)


class SmcBatch:
    """smc_step for a batch of vehicles of one design, with preallocated buffers: its array path.

    Built once per batch; each step is a fixed sequence of batch-sized numpy ops with the reference's
    terms folded first: q = a_d - lambda (v - v_d), so U^ = C^ v|v| + N^ + A^ q and K = dC v^2 + dA |q| + K0.
    """

    def __init__(self, vehicle: VehicleModel, ctrl: ControllerConfig, thrust: ThrustConfig,
                 shape: tuple[int, ...]) -> None:
        self.vehicle, self.ctrl, self.thrust = vehicle, ctrl, thrust
        self.gain_floor_n = vehicle.dN + vehicle.d + ctrl.eta * (vehicle.A + vehicle.dA)
        self._s, self._q, self._gain, self._u, self._tmp = (np.empty(shape) for _ in range(5))

    def step(self, z: np.ndarray | float, v: np.ndarray | float, z_d: np.ndarray | float, v_d: np.ndarray | float,
             a_d: np.ndarray | float) -> SmcOutput:
        """As smc_step; the output's arrays are this batch's buffers, which the next step overwrites."""
        veh, lam = self.vehicle, self.ctrl.lam
        s = np.subtract(z, z_d, out=self._s)  # Eq. 38: s = (v - v_d) + lambda (z - z_d)
        np.multiply(s, lam, out=s)
        np.add(s, v, out=s)
        np.subtract(s, v_d, out=s)
        q = np.multiply(v, -lam, out=self._q)
        np.add(q, a_d + lam * v_d, out=q)
        gain = np.abs(q, out=self._gain)  # Eq. 46
        np.multiply(gain, veh.dA, out=gain)
        tmp = np.multiply(v, v, out=self._tmp)
        np.multiply(tmp, veh.dC, out=tmp)
        np.add(gain, tmp, out=gain)
        np.add(gain, self.gain_floor_n, out=gain)
        u = np.abs(v, out=self._u)  # Eq. 44
        np.multiply(u, v, out=u)
        np.multiply(u, veh.C, out=u)
        np.multiply(q, veh.A, out=tmp)
        np.add(u, tmp, out=u)
        np.add(u, veh.N, out=u)
        if self.ctrl.switch == "sign":  # Eq. 45
            np.sign(s, out=tmp)
        else:  # Eq. 47
            np.divide(s, self.ctrl.phi, out=tmp)
            np.maximum(tmp, -1.0, out=tmp)  # the ufuncs: np.clip's Python wrapper costs more than its work here
            np.minimum(tmp, 1.0, out=tmp)
        np.multiply(tmp, gain, out=tmp)
        np.subtract(u, tmp, out=u)
        np.maximum(u, self.thrust.min_n, out=u)
        np.minimum(u, self.thrust.max_n, out=u)
        return SmcOutput(u, s, gain)
