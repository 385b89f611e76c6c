"""Electrical power and energy of thrust: thruster power curve plus a hotel load.

The curves and the hotel load: docs/paper.md, Thruster power and U2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from firmware_sim.control.trajectory import Trajectory
from firmware_sim.jit import kernel
from firmware_sim.layout import layout

GRAVITY = 9.80665  # m/s^2, standard gravity, for kgf

# BlueRobotics T200 near bollard conditions: thrust (kgf) -> electrical power (W), one thruster.
# Forward (the stronger, efficient direction; here it pushes down, the descent's thrust) as given in
# docs/paper.md, Thruster power and U2.
# Reverse (weaker, less efficient; pushes up) from Blue Robotics' published "T200 Public Performance Data
# 10-20V (September 2019)" (https://cad.bluerobotics.com/T200-Public-Performance-Data-10-20V-September-2019.xlsx),
# its 12 V and 16 V sheets, interpolated at these thrusts; each table's last point is its maximum thrust.
T200_CURVES: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "t200_12v": ((0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 3.71), (0.0, 3.6, 8.8, 26.4, 51.0, 79.0, 144.0, 203.0)),
    "t200_16v": ((0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 5.25), (0.0, 3.2, 9.2, 26.4, 54.0, 84.0, 157.0, 381.0)),
}
T200_REVERSE_CURVES: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "t200_12v": ((0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 2.92), (0.0, 4.8, 12.3, 37.8, 72.4, 112.8, 161.9, 205.0)),
    "t200_16v": ((0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.07), (0.0, 4.2, 12.2, 37.6, 75.0, 118.0, 225.5, 388.8)),
}
CURVES = (*T200_CURVES, "power_law")


def _linear_pieces(xs: tuple[float, ...], ys: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The table as interval starts, slopes and intercepts, so a value costs one search and one multiply-add."""
    slopes = np.array([(ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]) for i in range(len(xs) - 1)])
    return np.array(xs[:-1]), slopes, np.array([ys[i] - slopes[i] * xs[i] for i in range(len(slopes))])


# (curve, reverse) -> the table's pieces
_T200_PIECES = {(name, reverse): _linear_pieces(*tables[name])
                for reverse, tables in ((False, T200_CURVES), (True, T200_REVERSE_CURVES)) for name in tables}


def max_thrust_kgf(curve: str, reverse: bool) -> float:
    """The most one T200 gives on curve (kgf), forward or reverse: its table's last point; inf for the power law."""
    if curve not in T200_CURVES:
        return math.inf
    return (T200_REVERSE_CURVES if reverse else T200_CURVES)[curve][0][-1]


class PowerPiece(NamedTuple):
    """A straight piece of a tabulated power curve in the total thrust: from |U| = knot_n (N) on, the thrusters'
    power is intercept_w + slope_w_per_n |U| (W). A power table's forward and reverse arrays hold a piece a column,
    these fields their rows (PIECE); power_lines gives each field as an array over the pieces."""

    knot_n: float
    slope_w_per_n: float
    intercept_w: float


PIECE = layout(PowerPiece)


def power_lines(power: PowerModel, reverse: bool = False) -> PowerPiece | None:
    """A tabulated curve as straight pieces in the total thrust (each field an array, piece i at [i]), so
    power.power_w(U) = hotel_w + intercept_w[i] + slope_w_per_n[i] |U| on piece i (the last piece extends past the
    table); forward thrust (U >= 0) or, reverse, U < 0; None for the power law."""
    if power.curve not in T200_CURVES:
        return None
    starts, slopes, intercepts = _T200_PIECES[power.curve, reverse]  # per thruster, kgf -> W
    n = power.thrusters
    return PowerPiece(knot_n=starts * (n * GRAVITY), slope_w_per_n=slopes / GRAVITY, intercept_w=n * intercepts)


# (hotel_w, law_scale_w, law_exponent, forward, reverse), as PowerModel.table and electrical_power_w have it: a
# plain tuple, which numba's dispatch types at a fraction of a NamedTuple's cost, and the battery's drain is
# called with it every tick
PowerTable = tuple[float, float, float, np.ndarray, np.ndarray]
PIECES = 7  # straight pieces a power table holds (the T200 tables have 7; fewer are padded with pieces never on)


def padded(lines: PowerPiece) -> np.ndarray:
    """power_lines' pieces as the (PIECE.size, PIECES) array electrical_power_w reads; a padding piece's knot is
    NaN, so no thrust is on it."""
    out = np.zeros((PIECE.size, PIECES))
    out[PIECE.knot_n] = math.nan
    count = len(lines.knot_n)
    if count > PIECES:
        raise ValueError(f"a power table of {count} pieces: at most {PIECES}")
    out[:, :count] = lines  # a field a row: PIECE is laid out in PowerPiece's order
    return out


@kernel
def electrical_power_w(thrust_n: float, table: PowerTable) -> float:
    """Total electrical power (W) for a total thrust of thrust_n (N), from PowerModel.table.

    table = (hotel_w, law_scale_w, law_exponent, forward, reverse): forward and reverse are the straight
    pieces of power_lines (padded, PIECE's rows) for thrust >= 0 and < 0; with no pieces (zero columns) the power law
    scale |U|^exponent. |U| is on the last piece whose knot is <= |U| (the knots ascend), else the first. Each
    piece's slope and intercept are added times 1.0 for that piece and 0.0 for the others, so every value is read
    and none is chosen by address: a loop of vehicles around it vectorises (uvsitl.offline.simulate.fly_lanes).
    """
    hotel_w, scale_w, exponent, forward, reverse = table
    u = abs(thrust_n)
    if forward.shape[1] == 0:
        return hotel_w + scale_w * u ** exponent
    ahead = thrust_n >= 0.0
    slope = intercept = 0.0
    reached_forward = reached_reverse = True  # a first piece is on when no later knot is reached
    for i in range(PIECES):
        beyond_forward = forward[PIECE.knot_n, i + 1] <= u if i + 1 < PIECES else False
        beyond_reverse = reverse[PIECE.knot_n, i + 1] <= u if i + 1 < PIECES else False
        on_forward = 1.0 if ahead and reached_forward and not beyond_forward else 0.0
        on_reverse = 1.0 if not ahead and reached_reverse and not beyond_reverse else 0.0
        slope += on_forward * forward[PIECE.slope_w_per_n, i] + on_reverse * reverse[PIECE.slope_w_per_n, i]
        intercept += on_forward * forward[PIECE.intercept_w, i] + on_reverse * reverse[PIECE.intercept_w, i]
        reached_forward, reached_reverse = beyond_forward, beyond_reverse
    return hotel_w + intercept + slope * u


@kernel
def tabulated(table: PowerTable) -> bool:
    """True when a PowerModel.table's power comes from straight pieces (a T200 curve), False for the power law."""
    _, _, _, forward, _ = table
    return forward.shape[1] > 0


@kernel
def power_into(thrust_n: np.ndarray, table: PowerTable, out: np.ndarray) -> None:
    """out[i] = electrical_power_w(thrust_n[i]) (W)."""
    for i in range(thrust_n.size):
        out[i] = electrical_power_w(thrust_n[i], table)


@dataclass(frozen=True)
class PowerModel:
    """Power drawn for a thrust: |U| shared by `thrusters` identical thrusters, plus hotel_w always.

    curve: a T200 table (linear interpolation, extrapolated along its last slope), forward for U >= 0 and the
    weaker reverse one for U < 0, or 'power_law', T = k P^exponent per thruster (kgf, W) either way.
    """

    curve: str = "t200_16v"
    thrusters: int = 2
    power_law_k: float = 0.12
    power_law_exponent: float = 0.64
    hotel_w: float = 15.0
    table: PowerTable = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        forward, reverse = (power_lines(self, direction) for direction in (False, True))
        none = np.empty((PIECE.size, 0))
        n, law = self.thrusters, 1.0 / self.power_law_exponent
        scale_w = n * (1.0 / (n * GRAVITY * self.power_law_k)) ** law  # P = n (|U| / (n g k))^(1/exponent)
        object.__setattr__(self, "table", (float(self.hotel_w), scale_w, law,
                                           none if forward is None else padded(forward),
                                           none if reverse is None else padded(reverse)))

    def power_w(self, thrust_n: np.ndarray | float) -> np.ndarray | float:
        """Total electrical power (W): thrusters plus hotel load, for a thrust (N) or an array of them."""
        if np.ndim(thrust_n) == 0:
            return electrical_power_w(float(thrust_n), self.table)
        u = np.ascontiguousarray(thrust_n, dtype=float)
        out = np.empty(u.shape)
        power_into(u.ravel(), self.table, out.ravel())
        return out

    def thruster_power_w(self, thrust_n: np.ndarray | float) -> np.ndarray | float:
        """Electrical power of the thrusters alone (W), power_w less the hotel load."""
        return self.power_w(thrust_n) - self.hotel_w


def plan_energy_j(traj: Trajectory, power: PowerModel, t_until: float | None = None) -> float:
    """Energy (J) of flying the plan's designed thrust from its start to arrival (or to t_until).

    A few segments: the power kernel's source runs as plain Python, so `uvsitl plan` needs no compiler.
    """
    end = traj.t_end if t_until is None else t_until
    total = 0.0
    for seg in traj.segments:
        span = min(seg.t_end, end) - seg.t_start
        if span > 0.0 and math.isfinite(span):
            total += electrical_power_w.py_func(float(seg.thrust_n), power.table) * span
    return total
