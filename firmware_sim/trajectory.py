"""A planned depth reference: ordered constant-thrust segments with closed-form states (Eqs. 19-25).

Each segment solves A a + C v|v| = F for a constant net force F = U - N, written in the frame of
its direction of motion (speed nu >= 0, ``sign`` +1 down, -1 up) so one set of formulas serves
descents and ascents. ``Trajectory.sample`` evaluates any number of times at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

_LN2 = math.log(2.0)


def _log_cosh(x: np.ndarray) -> np.ndarray:
    return np.logaddexp(x, -x) - _LN2


def _log_sinh(x: np.ndarray) -> np.ndarray:
    return x + np.log1p(-np.exp(-2.0 * x)) - _LN2


def arc(nu0: float, force: float, A: float, C: float, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance, speed and acceleration after tau s under a constant net force (m, m/s, m/s^2).

    Solves A nu' = force - C nu^2 from speed nu0 >= 0 in the direction of motion: tanh/coth
    towards the terminal speed for force > 0 (Eqs. 19-20), tan to a stop for force < 0 (Eq. 25).
    """
    tau = np.asarray(tau, dtype=float)
    if force > 0.0:
        vt = math.sqrt(force / C)
        k = math.sqrt(C * force) / A
        if nu0 < vt:
            phi = math.atanh(nu0 / vt)
            x = k * tau + phi
            nu = vt * np.tanh(x)
            dist = (A / C) * (_log_cosh(x) - _log_cosh(np.float64(phi)))
        elif nu0 > vt:
            phi = math.atanh(vt / nu0)
            x = k * tau + phi
            nu = vt / np.tanh(x)
            dist = (A / C) * (_log_sinh(x) - _log_sinh(np.float64(phi)))
        else:
            nu = np.full_like(tau, vt)
            dist = vt * tau
    elif force < 0.0:
        w = math.sqrt(-force / C)
        k = math.sqrt(-C * force) / A
        phi = math.atan(nu0 / w)
        x = np.maximum(phi - k * tau, 0.0)
        nu = w * np.tan(x)
        dist = (A / C) * (np.log(np.cos(x)) - math.log(math.cos(phi)))
    else:
        nu = nu0 / (1.0 + C * nu0 * tau / A)
        dist = (A / C) * np.log1p(C * nu0 * tau / A)
    accel = (force - C * nu * nu) / A
    return dist, nu, accel


@dataclass(frozen=True)
class Segment:
    """One constant-thrust piece of a plan, in SI units and world frame (z down).

    kind: boost | accelerate | cruise | decelerate | brake | hold; force_n is the net force U - N in the frame of
    motion (``sign``: +1 moving down, -1 moving up); thrust_n is the designed thrust U.
    """

    kind: str
    t_start: float
    t_end: float
    z_start: float
    v_start: float
    z_end: float
    v_end: float
    thrust_n: float
    force_n: float
    sign: int
    A: float
    C: float

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Depth (m), velocity (m/s) and acceleration (m/s^2) at times t inside this segment."""
        tau = np.clip(np.asarray(t, dtype=float) - self.t_start, 0.0, None)
        if self.kind == "hold":
            zeros = np.zeros_like(tau)
            return zeros + self.z_start, zeros, zeros
        if self.kind == "cruise":
            return self.z_start + self.v_start * tau, np.full_like(tau, self.v_start), np.zeros_like(tau)
        dist, nu, accel = arc(self.sign * self.v_start, self.force_n, self.A, self.C, tau)
        return self.z_start + self.sign * dist, self.sign * nu, self.sign * accel

    def to_dict(self) -> dict:
        """JSON-ready description (SI units); the endless final hold has t_end_s None."""
        return {
            "kind": self.kind,
            "t_start_s": self.t_start,
            "t_end_s": self.t_end if math.isfinite(self.t_end) else None,
            "z_start_m": self.z_start,
            "v_start_mps": self.v_start,
            "z_end_m": self.z_end,
            "v_end_mps": self.v_end,
            "thrust_n": self.thrust_n,
        }


@dataclass(frozen=True)
class Trajectory:
    """A whole dive reference: segments in time order, ending with an endless hold at the target.

    plan: 'I', 'II', 'brake', 'hold', or stages joined by '+' (e.g. 'brake+II' after an overshoot);
    v_m: terminal speed of the first leg's drive thrust (m/s); z_e_star: the Plan I threshold
    distance of that leg (m, Eq. 28 and 32); t1/t2: end of acceleration / start of braking (s).
    """

    planner: str
    plan: str
    segments: tuple[Segment, ...]
    z_target: float
    v_m: float
    z_e_star: float
    t1: float
    t2: float
    _starts: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_starts", np.array([s.t_start for s in self.segments]))

    @property
    def t_start(self) -> float:
        return self.segments[0].t_start

    @property
    def t_end(self) -> float:
        """Planned arrival time (s): the start of the final hold."""
        return self.segments[-1].t_start

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    @property
    def v_max(self) -> float:
        """Largest planned speed (m/s)."""
        return max(max(abs(s.v_start), abs(s.v_end)) for s in self.segments)

    def segment_index(self, t: np.ndarray) -> np.ndarray:
        """Index of the segment active at each time t (times before the start map to the first)."""
        return np.clip(np.searchsorted(self._starts, np.asarray(t, dtype=float), side="right") - 1, 0, None)

    def sample(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference depth z_d (m), velocity v_d (m/s) and acceleration a_d (m/s^2) at times t."""
        t_arr = np.atleast_1d(np.asarray(t, dtype=float))
        idx = self.segment_index(t_arr)
        z = np.empty_like(t_arr)
        v = np.empty_like(t_arr)
        a = np.empty_like(t_arr)
        for i in np.unique(idx):
            mask = idx == i
            z[mask], v[mask], a[mask] = self.segments[i].sample(t_arr[mask])
        if np.ndim(t) == 0:
            return z[0], v[0], a[0]
        return z, v, a

    def designed_thrust(self, t: np.ndarray | float) -> np.ndarray:
        """The plan's thrust U (N) at times t."""
        thrusts = np.array([s.thrust_n for s in self.segments])
        return thrusts[self.segment_index(t)]

    def to_dict(self) -> dict:
        """JSON-ready summary with the paper's design quantities."""
        return {
            "planner": self.planner,
            "plan": self.plan,
            "z_start_m": self.segments[0].z_start,
            "z_target_m": self.z_target,
            "t_start_s": self.t_start,
            "t1": self.t1,
            "t2": self.t2,
            "t_end": self.t_end,
            "v_max": self.v_max,
            "v_m": self.v_m,
            "z_e_star": self.z_e_star,
            "segments": [s.to_dict() for s in self.segments],
        }
