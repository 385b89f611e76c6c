"""Following a planned dive: the active Trajectory, the reference on it each tick, replanning and arrival.

A new goal is planned from the current reference (z_d, v_d) while a plan is active, so replanning
mid-dive is seamless for the SMC; with no plan it starts from the estimated depth and velocity.

Ticks come at a steady rate, so the per-tick reference is sampled ahead: one vectorised
Trajectory.sample over the next BLOCK_TICKS predicted tick times, then a list lookup per tick. A tick
off the predicted times (an irregular rate) is sampled on its own, as is any time between ticks.
"""

from __future__ import annotations

import math

import numpy as np

from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.planner import plan
from firmware_sim.trajectory import Trajectory

BLOCK_TICKS = 200            # predicted tick times sampled per vectorised call
GRID_TOLERANCE_S = 1e-9      # a tick this close to a predicted time takes that time's sample
MIN_GRID_HITS = 8            # a grid missed sooner than this means irregular ticks: sample alone for a block


class Guidance:
    """The active plan (None: no depth goal), the segment it is in, and whether it has arrived."""

    def __init__(self) -> None:
        self.plan: Trajectory | None = None
        self.target_depth_m = math.nan
        self.arrived = True
        self._seg_index = 0
        self._last_tick_s: float | None = None
        self._grid: tuple[float, float, list[float], list[float], list[float]] | None = None
        self._grid_hits = 0
        self._alone = 0

    def clear(self) -> None:
        """No depth goal any more (disarmed, a manual mode, the pilot flying ALT_HOLD)."""
        self.plan, self.target_depth_m, self.arrived = None, math.nan, True
        self._start_following()

    def _start_following(self) -> None:
        self._seg_index, self._grid, self._grid_hits = 0, None, 0

    def replan(self, depth_m: float, t: float, z_est: float, v_est: float, vehicle: VehicleModel,
               thrust: ThrustConfig, planner: PlannerConfig) -> Trajectory:
        """Plan to depth_m (m) at t (s) and make it the active plan; raises PlanError and changes nothing."""
        z0, v0 = (z_est, v_est) if self.plan is None else self.reference(t)[:2]
        traj = plan(z0, v0, depth_m, vehicle, thrust, planner, t)
        self.plan, self.target_depth_m, self.arrived = traj, float(depth_m), False
        self._start_following()
        return traj

    def tick_reference(self, t: float) -> tuple[float, float, float]:
        """reference(t) for the autopilot tick at t, from samples taken ahead at the predicted tick times."""
        last, self._last_tick_s = self._last_tick_s, t
        grid = self._grid
        if grid is not None:
            t0, dt, zs, vs, accs = grid
            j = round((t - t0) / dt)
            if 0 <= j < len(zs) and abs(t0 + j * dt - t) <= GRID_TOLERANCE_S:
                self._grid_hits += 1
                return zs[j], vs[j], accs[j]
            if self._grid_hits < MIN_GRID_HITS:
                self._alone = BLOCK_TICKS
            self._grid = None
        if self._alone > 0 or last is None or not t > last:
            self._alone = max(self._alone - 1, 0)
            return self.reference(t)
        dt = t - last
        times = t + dt * np.arange(BLOCK_TICKS)
        z, v, a = self.plan.sample(times)
        self._grid, self._grid_hits = (t, dt, z.tolist(), v.tolist(), a.tolist()), 1
        return self._grid[2][0], self._grid[3][0], self._grid[4][0]

    def reference(self, t: float) -> tuple[float, float, float]:
        """(z_d, v_d, a_d) of the active plan at t (not before the last call), walking the segments forward."""
        segs = self.plan.segments
        i = self._seg_index
        last = len(segs) - 1
        while i < last and t >= segs[i + 1].t_start:
            i += 1
        self._seg_index = i
        seg = segs[i]
        if seg.kind == "hold":
            return float(seg.z_start), 0.0, 0.0
        z, v, a = seg.sample(t)
        return float(z), float(v), float(a)

    def check_arrival(self, t: float, depth_m: float, tolerance_m: float) -> bool:
        """True once, at the first tick after the planned arrival that finds the vehicle within tolerance."""
        if self.plan is None or self.arrived or t < self.plan.t_end \
                or abs(depth_m - self.target_depth_m) > tolerance_m:
            return False
        self.arrived = True
        return True
