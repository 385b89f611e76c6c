"""One parameter of the firmware's table: its name, default, limits and meaning (firmware_sim.vehicle.params)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (<= 16 chars), default, inclusive limits, integer or float, what it means.

    read_only: fixed by the process that runs the firmware (e.g. SYSID_THISMAV comes from --sysid);
    physical: min..max is what the thrusters can give (N), and a refusal says so;
    choices: the only values within min..max that are modelled (empty: all are).
    """

    name: str
    default: float
    min: float
    max: float
    integer: bool
    doc: str
    read_only: bool = False
    physical: bool = False
    choices: tuple[float, ...] = ()
