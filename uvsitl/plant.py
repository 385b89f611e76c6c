"""The depth plant: A z'' + C z'|z'| + N = U + D (Eq. 7 / 37) with the uncertainty of Eqs. 48-51.

The plant has its own true parameters; it never sees the controller's estimates. All functions work
on scalars and on numpy arrays (one element per vehicle), so Monte-Carlo runs share this code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from firmware_sim.model import VehicleModel


@dataclass(frozen=True)
class PlantParams:
    """True plant coefficients and the time-varying uncertainty.

    A (kg), C (kg/m), N (N) are the nominal values; the plant uses A (1 + a sin(2|z'| t + wobble_phase)) and
    C (1 + a_c sin(2|z'| t + wobble_phase)) (Eqs. 48-49, one sine; a_c None means a_c = a), N unchanged
    (Eq. 50), and the disturbance D = disturbance_n sin(omega t + phase) (Eq. 51) plus a steady current_n
    (N, positive down).
    Any field may be a numpy array (one element per vehicle) for Monte-Carlo batches.
    """

    A: float = 89.0
    C: float = 52.0
    N: float = 6.0
    a: float = 0.0
    disturbance_n: float = 0.0
    omega: float = 2.0
    phase: float = math.pi
    current_n: float = 0.0
    a_c: float | None = None
    wobble_phase: float = 0.0

    @classmethod
    def nominal(cls, vehicle: VehicleModel, **kw: float) -> PlantParams:
        """A plant equal to the controller's estimates, with optional uncertainty keywords."""
        return cls(A=vehicle.A, C=vehicle.C, N=vehicle.N, **kw)


def _sin(x: np.ndarray | float) -> np.ndarray | float:
    """sin in plain float math for one vehicle (numpy's per-call cost dominates there), numpy for arrays."""
    return math.sin(x) if isinstance(x, float) else np.sin(x)


def disturbance(t: np.ndarray | float, p: PlantParams) -> np.ndarray | float:
    """External force D (N) at time t (s), Eq. 51."""
    return p.disturbance_n * _sin(p.omega * t + p.phase) + p.current_n


def acceleration(t: np.ndarray | float, v: np.ndarray | float, thrust_n: np.ndarray | float,
                 p: PlantParams) -> np.ndarray | float:
    """z'' (m/s^2) from Eq. 37 with quadratic drag and the Eqs. 48-51 variations."""
    a_c = p.a if p.a_c is None else p.a_c
    if isinstance(p.a, np.ndarray) or isinstance(a_c, np.ndarray) or p.a or a_c:
        wobble = _sin(2.0 * abs(v) * t + p.wobble_phase)
        a_coef, c_coef = p.A * (1.0 + p.a * wobble), p.C * (1.0 + a_c * wobble)
    else:
        a_coef, c_coef = p.A, p.C
    return (thrust_n + disturbance(t, p) - c_coef * v * abs(v) - p.N) / a_coef


def rk4_step(t: float, z: np.ndarray | float, v: np.ndarray | float, thrust_n: np.ndarray | float,
             dt: float, p: PlantParams) -> tuple[np.ndarray | float, np.ndarray | float]:
    """Advance depth z (m) and velocity v (m/s) by dt (s) under a constant thrust (classic RK4)."""
    h = 0.5 * dt
    a1 = acceleration(t, v, thrust_n, p)
    v2 = v + h * a1
    a2 = acceleration(t + h, v2, thrust_n, p)
    v3 = v + h * a2
    a3 = acceleration(t + h, v3, thrust_n, p)
    v4 = v + dt * a3
    a4 = acceleration(t + dt, v4, thrust_n, p)
    z_next = z + dt * (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0
    v_next = v + dt * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0
    return z_next, v_next
