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
from firmware_sim.layout import layout
from firmware_sim.model import ControllerConfig, ThrustConfig, VehicleModel


class SmcDesign(NamedTuple):
    """The controller as smc_law reads it (the row DESIGN): the nominal model and its bounds (VehicleModel), the
    surface and its boundary layer (ControllerConfig), the thrust bounds (ThrustConfig)."""

    A: float             # kg
    C: float             # kg/m
    N: float             # N
    dA: float
    dC: float
    dN: float
    d: float             # N, the disturbance's bound
    lam: float           # 1/s
    phi: float           # m/s
    eta: float           # m/s^2
    sign_switch: bool    # Eq. 45's sign, else Eq. 47's saturation
    min_n: float         # N
    max_n: float
    integral: bool       # the integral surface


DESIGN = layout(SmcDesign)


class SmcOutput(NamedTuple):
    """Thrust command U (N, clipped to the bounds), sliding variable s (m/s) and gain K (N).

    A NamedTuple: built every autopilot tick, where a frozen dataclass's construction costs more than the law.
    """

    thrust_n: float
    s: float
    gain_n: float


def smc_design(vehicle: VehicleModel, ctrl: ControllerConfig, thrust: ThrustConfig) -> np.ndarray:
    """The controller as the float row smc_law reads (DESIGN; a flag 1.0 when set)."""
    return DESIGN.pack(SmcDesign(A=vehicle.A, C=vehicle.C, N=vehicle.N, dA=vehicle.dA, dC=vehicle.dC, dN=vehicle.dN,
                                 d=vehicle.d, lam=ctrl.lam, phi=ctrl.phi, eta=ctrl.eta,
                                 sign_switch=ctrl.switch == "sign", min_n=thrust.min_n, max_n=thrust.max_n,
                                 integral=ctrl.integral))


@kernel
def smc_integrate(integral: float, e: float, dt: float, design: np.ndarray) -> float:
    """int(e) (m s) after dt (s) more of the depth error e = z - z_d (m), clamped to |lambda^2 int(e)| <= phi
    (the anti-windup of the module docstring); 0 without the design's integral flag."""
    bound = design[DESIGN.phi] / (design[DESIGN.lam] * design[DESIGN.lam])
    out = integral + e * dt
    out = -bound if out < -bound else bound if out > bound else out
    return out if design[DESIGN.integral] == 1.0 else 0.0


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
    lam, phi = design[DESIGN.lam], design[DESIGN.phi]
    mass, drag, buoyancy = design[DESIGN.A], design[DESIGN.C], design[DESIGN.N]
    low, high = design[DESIGN.min_n], design[DESIGN.max_n]
    integral_on, sign_switch = design[DESIGN.integral], design[DESIGN.sign_switch]
    ev = v - v_d
    a_max = mass + design[DESIGN.dA]
    if integral_on == 1.0:
        e = z - z_d
        s = ev + 2.0 * lam * e + lam * lam * integral
        a_r = a_d - 2.0 * lam * ev - lam * lam * e
        u_hat = drag * v * abs(v) + buoyancy + mass * a_r
    else:  # the paper's expressions, term by term
        s = ev + lam * (z - z_d)
        a_r = a_d - lam * ev
        u_hat = drag * v * abs(v) + buoyancy + mass * a_d - lam * mass * ev
    gain = (design[DESIGN.dC] * v * v + design[DESIGN.dA] * abs(a_r) + design[DESIGN.dN] + design[DESIGN.d]
            + design[DESIGN.eta] * a_max)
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
