"""Sliding-mode depth controller with bounded thrust (paper Eqs. 38-47), optionally with integral action.

With the design's integral flag (controller.integral, SMC_INTEGRAL) the surface is Slotine & Li's integral
form (Applied Nonlinear Control, 1991, Sec. 7.1: s = (d/dt + lambda)^2 int(e) for a second-order plant),
s = e' + 2 lambda e + lambda^2 int(e): at rest s = lambda^2 int(e), so a steady force the boundary layer
holds (s = phi D / K) is held with e = 0. Anti-windup: int(e) is clamped to |lambda^2 int(e)| <= phi, the
most a force within the design bounds (D <= K) ever asks of it, so it never winds beyond the boundary layer.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from firmware_sim.jit import kernel
from firmware_sim.model import ControllerConfig, ThrustConfig, VehicleModel

DESIGN_FIELDS = ("A", "C", "N", "dA", "dC", "dN", "d", "lam", "phi", "eta", "sign_switch", "min_n", "max_n",
                 "integral")
A, C, N, DA, DC, DN, D, LAM, PHI, ETA, SIGN_SWITCH, MIN_N, MAX_N, INTEGRAL = range(len(DESIGN_FIELDS))


class SmcOutput(NamedTuple):
    """Thrust command U (N, clipped to the bounds), sliding variable s (m/s) and gain K (N).

    A NamedTuple: built every autopilot tick, where a frozen dataclass's construction costs more than the law.
    """

    thrust_n: float
    s: float
    gain_n: float


def smc_design(vehicle: VehicleModel, ctrl: ControllerConfig, thrust: ThrustConfig) -> np.ndarray:
    """The controller as the float row smc_law reads (DESIGN_FIELDS; sign_switch 1.0 for Eq. 45's sign,
    integral 1.0 for the integral surface)."""
    return np.array([vehicle.A, vehicle.C, vehicle.N, vehicle.dA, vehicle.dC, vehicle.dN, vehicle.d, ctrl.lam,
                     ctrl.phi, ctrl.eta, 1.0 if ctrl.switch == "sign" else 0.0, thrust.min_n, thrust.max_n,
                     1.0 if ctrl.integral else 0.0])


@kernel
def smc_integrate(integral: float, e: float, dt: float, design: np.ndarray) -> float:
    """int(e) (m s) after dt (s) more of the depth error e = z - z_d (m), clamped to |lambda^2 int(e)| <= phi
    (the anti-windup of the module docstring); 0 without the design's integral flag."""
    bound = design[PHI] / (design[LAM] * design[LAM])
    out = integral + e * dt
    out = -bound if out < -bound else bound if out > bound else out
    return out if design[INTEGRAL] == 1.0 else 0.0


@kernel
def smc_law(z: float, v: float, z_d: float, v_d: float, a_d: float, integral: float,
            design: np.ndarray) -> tuple[float, float, float]:
    """(U, s, K) for measured depth z (m) and velocity v (m/s) tracking (z_d, v_d, a_d), design from smc_design,
    integral the error's integral (m s, smc_integrate; read only with the design's integral flag).

    s = e' + lambda e (Eq. 38); U = C^ v|v| + N^ + A^ a_r - K sw(s / phi) (Eq. 44) with the reference
    acceleration a_r = a_d - lambda (v - v_d), K = dC v^2 + dA |a_r| + dN + d + eta A_max (Eq. 46), clipped
    to [min, max]. Integral surface: s = e' + 2 lambda e + lambda^2 int(e), a_r = a_d - 2 lambda e' - lambda^2 e
    (s' = z'' - a_r, so the same Eqs. 44-46 hold on it). The design is read before any choice, so a loop over
    vehicles runs the choices as selects (uvsitl.offline.simulate.fly_lanes).
    """
    lam, mass, drag, buoyancy, phi = design[LAM], design[A], design[C], design[N], design[PHI]
    low, high, integral_on, sign_switch = design[MIN_N], design[MAX_N], design[INTEGRAL], design[SIGN_SWITCH]
    ev = v - v_d
    a_max = mass + design[DA]
    if integral_on == 1.0:
        e = z - z_d
        s = ev + 2.0 * lam * e + lam * lam * integral
        a_r = a_d - 2.0 * lam * ev - lam * lam * e
        u_hat = drag * v * abs(v) + buoyancy + mass * a_r
    else:  # the paper's expressions, term by term
        s = ev + lam * (z - z_d)
        a_r = a_d - lam * ev
        u_hat = drag * v * abs(v) + buoyancy + mass * a_d - lam * mass * ev
    gain = design[DC] * v * v + design[DA] * abs(a_r) + design[DN] + design[D] + design[ETA] * a_max
    if sign_switch == 1.0:  # Eq. 45
        sw = 1.0 if s > 0.0 else -1.0 if s < 0.0 else s  # 0 at 0, and NaN stays NaN (as np.sign)
    else:  # Eq. 47
        sw = s / phi
        sw = -1.0 if sw < -1.0 else 1.0 if sw > 1.0 else sw
    u = u_hat - gain * sw
    u = low if u < low else high if u > high else u  # NaN stays NaN
    return u, s, gain


def smc_step(z: float, v: float, z_d: float, v_d: float, a_d: float, vehicle: VehicleModel, ctrl: ControllerConfig,
             thrust: ThrustConfig, integral: float = 0.0) -> SmcOutput:
    """smc_law for one vehicle with its configuration objects (integral: int(e), m s, for the integral surface)."""
    return SmcOutput(*smc_law(z, v, z_d, v_d, a_d, integral, smc_design(vehicle, ctrl, thrust)))
