"""Battery state from the power model integrated over the thrust command: energy, charge, voltage, current.

PowerModel.power_w is vectorised numpy; the autopilot needs one value per tick, so the curve is tabulated
once over the thrust range and interpolated with plain floats: exact on the T200 table's linear pieces,
within 0.1 % in the few 0.1 N cells that straddle one of its breakpoints.
"""

from __future__ import annotations

import numpy as np

from firmware_sim.energy import PowerModel

CELL_FULL_V = 4.2    # V, Li-ion cell charged
CELL_EMPTY_V = 3.3   # V, Li-ion cell at its rated capacity used
TABLE_STEPS = 2000


class PowerTable:
    """Electrical power (W) of a thrust (N) over [min_n, max_n], by linear interpolation in a fine table."""

    def __init__(self, power: PowerModel, min_n: float, max_n: float) -> None:
        self.min_n, self.max_n = min_n, max_n
        self._step = (max_n - min_n) / TABLE_STEPS
        self._watts = [float(w) for w in power.power_w(np.linspace(min_n, max_n, TABLE_STEPS + 1))]

    def power_w(self, thrust_n: float) -> float:
        """Power at thrust_n (N), clamped to the table's range."""
        x = (min(max(thrust_n, self.min_n), self.max_n) - self.min_n) / self._step
        i = min(int(x), TABLE_STEPS - 1)
        w = self._watts
        return w[i] + (w[i + 1] - w[i]) * (x - i)


class Battery:
    """Energy (J) and charge (mAh) drawn so far; voltage falls linearly with the charge used."""

    def __init__(self, table: PowerTable, cells: int) -> None:
        self.table = table
        self.cells = cells
        self.energy_j = 0.0
        self.consumed_mah = 0.0
        self.current_a = 0.0
        self.voltage_v = cells * CELL_FULL_V

    def drain(self, thrust_n: float, dt_s: float, capacity_mah: float) -> None:
        """Draw the power of thrust_n (N) for dt_s (s) from a battery of capacity_mah."""
        watts = self.table.power_w(thrust_n)
        self.current_a = watts / self.voltage_v
        self.energy_j += watts * dt_s
        self.consumed_mah += self.current_a * dt_s / 3.6
        used = min(self.consumed_mah / capacity_mah, 1.0) if capacity_mah > 0.0 else 0.0
        self.voltage_v = self.cells * (CELL_FULL_V - (CELL_FULL_V - CELL_EMPTY_V) * used)

    def remaining_pct(self, capacity_mah: float) -> float:
        """Charge left (%), 0..100."""
        if capacity_mah <= 0.0:
            return 0.0
        return max(0.0, 100.0 * (1.0 - self.consumed_mah / capacity_mah))
