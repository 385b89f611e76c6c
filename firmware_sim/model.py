"""Typed parameter sets of the depth model and the controller (paper Tables 1-2), SI units."""

from __future__ import annotations

from dataclasses import dataclass

PLANNERS = ("eet", "time-optimal", "eet-boost")  # PlannerConfig.kind's choices, as EET_PLANNER 0, 1, 2
SWITCHES = ("sat", "sign")                       # ControllerConfig.switch's choices, as SMC_SWITCH 0, 1


@dataclass(frozen=True)
class VehicleModel:
    """Estimates and bounds of A z'' + C z'|z'| + N = U + D (Eq. 7 / 37, Table 1).

    A: kg (mass plus added mass), C: kg/m (quadratic drag), N: N (net buoyancy, > 0 floats),
    dA, dC, dN: bounds on the estimation errors, d: N bound on |D|.
    """

    A: float = 89.0
    C: float = 52.0
    N: float = 6.0
    dA: float = 17.8
    dC: float = 10.4
    dN: float = 0.0
    d: float = 5.0


@dataclass(frozen=True)
class ThrustConfig:
    """Designed thrusts and bounds in N (Table 2); positive pushes down.

    u1_n: braking thrust of a descent, u2_n: cruise thrust of a descent, min_n/max_n: bounds. The paper bounds
    U to [-100, 100] N; two T200s at 16 V (the default energy model) push at most 79.8 N up, so min_n is that
    (the paper's figures never command below -27 N).
    """

    u1_n: float = 0.0
    u2_n: float = 46.0
    min_n: float = -79.8
    max_n: float = 100.0


@dataclass(frozen=True)
class ControllerConfig:
    """Sliding-mode gains (Eqs. 38-47, Table 2): lam 1/s, phi m/s, eta m/s^2, switch 'sat' or 'sign'; integral:
    the integral sliding surface (firmware_sim.control.smc; off: the paper's Eq. 38)."""

    lam: float = 5.0
    phi: float = 0.1
    eta: float = 0.001
    switch: str = "sat"
    integral: bool = False


@dataclass(frozen=True)
class PlannerConfig:
    """Planner choice: kind 'eet', 'eet-boost' or 'time-optimal'; xi of Eq. 26; continuous cruise; max goal depth in m.

    eet-boost only: a descent first drives at boost_n (N, above U2) until boost_fraction of the way from
    its start speed to the speed from which coasting would stop at the target (at most xi v_m).
    """

    kind: str = "eet"
    xi: float = 0.996
    continuous: bool = False
    max_depth_m: float = 100.0
    boost_n: float = 19.61
    boost_fraction: float = 0.63
