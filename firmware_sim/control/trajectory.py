"""A planned depth reference: ordered constant-thrust segments with closed-form states (Eqs. 19-25).

Each segment solves A a + C v|v| = F for a constant net force F = U - N, written in the frame of
its direction of motion (speed nu >= 0, ``sign`` +1 down, -1 up) so one set of formulas serves
descents and ascents. The states are evaluated on floats by compiled kernels (firmware_sim.jit)
that read a trajectory as its ``table``: one float row per segment (SegmentRow, laid out as SEGMENT).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from firmware_sim.jit import kernel
from firmware_sim.layout import layout

HOLD, CRUISE, ARC = 0.0, 1.0, 2.0  # row kinds: every kind but hold and cruise is an arc
KIND_CODES = {"hold": HOLD, "cruise": CRUISE}


class SegmentRow(NamedTuple):
    """A segment as the kernels read it (a row of Trajectory.table, SEGMENT): Segment's fields of these names,
    its kind as HOLD, CRUISE or ARC."""

    kind: float
    t_start: float
    z_start: float
    v_start: float
    force_n: float
    sign: float
    A: float
    C: float


class Reference(NamedTuple):
    """The reference at a time: depth z_d (m), velocity v_d (m/s), acceleration a_d (m/s^2): a row of sample_grid's
    array (REFERENCE)."""

    z_d: float
    v_d: float
    a_d: float


SEGMENT = layout(SegmentRow)
REFERENCE = layout(Reference)
REFERENCE_SIZE = REFERENCE.size  # for the kernels, which read a layout's members only


@kernel
def arc(nu0: float, force: float, A: float, C: float, tau: float) -> tuple[float, float, float]:
    """Distance, speed and acceleration after tau s under a constant net force (m, m/s, m/s^2).

    Solves A nu' = force - C nu^2 from speed nu0 >= 0 in the direction of motion: tanh/coth
    towards the terminal speed for force > 0 (Eqs. 19-20), tan to a stop for force < 0 (Eq. 25).
    ln cosh and ln sinh are written so that they do not overflow for large arguments.
    """
    if force > 0.0:
        vt = math.sqrt(force / C)
        k = math.sqrt(C * force) / A
        if nu0 < vt:
            phi = math.atanh(nu0 / vt)
            x = k * tau + phi
            nu = vt * math.tanh(x)
            dist = (A / C) * ((x + math.log1p(math.exp(-2.0 * x))) - (phi + math.log1p(math.exp(-2.0 * phi))))
        elif nu0 > vt:
            phi = math.atanh(vt / nu0)
            x = k * tau + phi
            nu = vt / math.tanh(x)
            dist = (A / C) * ((x + math.log1p(-math.exp(-2.0 * x))) - (phi + math.log1p(-math.exp(-2.0 * phi))))
        else:
            nu = vt
            dist = vt * tau
    elif force < 0.0:
        w = math.sqrt(-force / C)
        k = math.sqrt(-C * force) / A
        phi = math.atan(nu0 / w)
        x = max(phi - k * tau, 0.0)
        nu = w * math.tan(x)
        dist = (A / C) * (math.log(math.cos(x)) - math.log(math.cos(phi)))
    else:
        nu = nu0 / (1.0 + C * nu0 * tau / A)
        dist = (A / C) * math.log1p(C * nu0 * tau / A)
    return dist, nu, (force - C * nu * nu) / A


@kernel
def segment_state(row: np.ndarray, t: float) -> tuple[float, float, float]:
    """Depth (m), velocity (m/s) and acceleration (m/s^2) at time t (s) on the segment of a table row."""
    tau = max(t - row[SEGMENT.t_start], 0.0)
    if row[SEGMENT.kind] == HOLD:
        return row[SEGMENT.z_start], 0.0, 0.0
    if row[SEGMENT.kind] == CRUISE:
        return row[SEGMENT.z_start] + row[SEGMENT.v_start] * tau, row[SEGMENT.v_start], 0.0
    sign = row[SEGMENT.sign]
    dist, nu, accel = arc(sign * row[SEGMENT.v_start], row[SEGMENT.force_n], row[SEGMENT.A], row[SEGMENT.C], tau)
    return row[SEGMENT.z_start] + sign * dist, sign * nu, sign * accel


@kernel
def reference(table: np.ndarray, t: float) -> tuple[float, float, float]:
    """(z_d, v_d, a_d) at time t (s) on the segment active then (times before the start: the first)."""
    i = 0
    while i + 1 < table.shape[0] and table[i + 1, SEGMENT.t_start] <= t:
        i += 1
    return segment_state(table[i], t)


@kernel
def sample_into(table: np.ndarray, times: np.ndarray, out: np.ndarray) -> None:
    """out[k] = the Reference (REFERENCE) at each of times[k] (s), for a trajectory's table."""
    for k in range(times.size):
        out[k, REFERENCE.z_d], out[k, REFERENCE.v_d], out[k, REFERENCE.a_d] = reference(table, times[k])


@kernel
def sample_grid(table: np.ndarray, t_start: float, dt: float, out: np.ndarray) -> None:
    """out[k] = the Reference (REFERENCE) at t = t_start + k dt (s) for each row k of out (the fixed-step loops'
    reference): the caller allocates, so a kernel calling it need not load numba's array constructors."""
    for k in range(out.shape[0]):
        out[k, REFERENCE.z_d], out[k, REFERENCE.v_d], out[k, REFERENCE.a_d] = reference(table, t_start + dt * k)


def _sample(table: np.ndarray, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(z, v, a) at times t: floats for a scalar t, arrays of t's shape otherwise."""
    if np.ndim(t) == 0:
        return reference(table, float(t))
    times = np.ascontiguousarray(t, dtype=float)
    out = np.empty((times.size, REFERENCE.size))
    sample_into(table, times.ravel(), out)
    return tuple(out[:, j].reshape(times.shape) for j in REFERENCE)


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
    @functools.cached_property
    def row(self) -> np.ndarray:
        """The segment as the kernels read it (SEGMENT), made on first use: planning pays nothing for it."""
        return SEGMENT.pack(self, kind=KIND_CODES.get(self.kind, ARC))

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def sample(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Depth (m), velocity (m/s) and acceleration (m/s^2) at times t inside this segment."""
        return _sample(self.row[None, :], t)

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
    @functools.cached_property
    def table(self) -> np.ndarray:
        """One row per segment (Segment.row), what the reference kernels read; made on first use."""
        return np.array([s.row for s in self.segments])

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
        starts = self.table[:, SEGMENT.t_start]
        return np.clip(np.searchsorted(starts, np.asarray(t, dtype=float), side="right") - 1, 0, None)

    def sample(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference depth z_d (m), velocity v_d (m/s) and acceleration a_d (m/s^2) at times t."""
        return _sample(self.table, t)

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
