"""Battery state from the power model integrated over the thrust command: energy, charge, voltage, current."""

from __future__ import annotations

from firmware_sim.control.energy import PowerModel, PowerTable, electrical_power_w
from firmware_sim.jit import kernel

CELL_FULL_V = 4.2    # V, Li-ion cell charged
CELL_EMPTY_V = 3.3   # V, Li-ion cell at its rated capacity used


@kernel
def drain(energy_j: float, consumed_mah: float, voltage_v: float, thrust_n: float, dt_s: float, capacity_mah: float,
          cells: int, power: PowerTable) -> tuple[float, float, float, float]:
    """(energy_j, consumed_mah, current_a, voltage_v) after drawing the power of thrust_n (N) for dt_s (s).

    The current is the power over the voltage before the draw; the voltage then falls linearly with the
    share of capacity_mah used (a capacity <= 0 keeps it full).
    """
    watts = electrical_power_w(thrust_n, power)
    current_a = watts / voltage_v
    consumed_mah += current_a * dt_s / 3.6
    used = min(consumed_mah / capacity_mah, 1.0) if capacity_mah > 0.0 else 0.0
    return energy_j + watts * dt_s, consumed_mah, current_a, cells * (CELL_FULL_V - (CELL_FULL_V - CELL_EMPTY_V) * used)


class Battery:
    """Energy (J) and charge (mAh) drawn so far; voltage falls linearly with the charge used."""

    def __init__(self, power: PowerModel, cells: int) -> None:
        self.power = power
        self.cells = cells
        self.energy_j = 0.0
        self.consumed_mah = 0.0
        self.current_a = 0.0
        self.voltage_v = cells * CELL_FULL_V

    def drain(self, thrust_n: float, dt_s: float, capacity_mah: float) -> None:
        """Draw the power of thrust_n (N) for dt_s (s) from a battery of capacity_mah."""
        self.energy_j, self.consumed_mah, self.current_a, self.voltage_v = drain(
            self.energy_j, self.consumed_mah, self.voltage_v, float(thrust_n), float(dt_s), float(capacity_mah),
            self.cells, self.power.table)

    def remaining_pct(self, capacity_mah: float) -> float:
        """Charge left (%), 0..100."""
        if capacity_mah <= 0.0:
            return 0.0
        return max(0.0, 100.0 * (1.0 - self.consumed_mah / capacity_mah))
