"""Failsafes as ArduSub runs them (ArduSub/failsafe.cpp): GCS heartbeat, pilot input, depth limit, battery, sensor,
leak, the estimator (EKF) and the enclosure's internal pressure and temperature.

Pure decisions on simulated time: FailsafeMonitor says what tripped and which action to take; the
autopilot applies the action (disarm, mode change) and announces it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# FS_GCS_ENABLE (ArduSub defines.h): what to do when the GCS heartbeat is lost
FS_GCS_DISABLED, FS_GCS_WARN_ONLY, FS_GCS_DISARM, FS_GCS_HOLD, FS_GCS_SURFACE = range(5)
# FS_PILOT_INPUT: 0 disabled, 1 warn only, 2 disarm
FS_PILOT_INPUT_DISABLED, FS_PILOT_INPUT_WARN, FS_PILOT_INPUT_DISARM = range(3)
# FS_LEAK_ENABLE (ArduSub defines.h): 0 disabled, 1 warn only, 2 surface
FS_LEAK_DISABLED, FS_LEAK_WARN_ONLY, FS_LEAK_SURFACE = range(3)
# BATT_FS_LOW_ACT / BATT_FS_CRT_ACT (Sub's Failsafe_Action): 0 none, 1 warn, 2 disarm, 3 surface
BATT_ACTION_NONE, BATT_ACTION_WARN, BATT_ACTION_DISARM, BATT_ACTION_SURFACE = range(4)
GCS_WARN_PERIOD_S = 30.0
LEAK_WARN_PERIOD_S = 20.0    # "Leak Detected" repeats this often while the detector reports water
EKF_BAD_S = 2.0              # s a test ratio must stay at or past FS_EKF_THRESH before the EKF failsafe
EKF_WARN_PERIOD_S = 20.0     # "EKF bad" at most this often
ENCLOSURE_BAD_S = 2.0        # s the enclosure's pressure or temperature must stay too high before its failsafe
ENCLOSURE_WARN_PERIOD_S = 30.0   # "Internal pressure critical!" (temperature) 30 s after the last good reading, then
                                 # every 30 s
DEPTH_LIMIT_MARGIN_M = 0.5   # m beyond FS_DEPTH_MAX before surfacing, so tracking a goal on the limit never trips it

# Actions the autopilot knows how to apply (neutral: the pilot's sticks centred).
WARN, DISARM, HOLD, SURFACE, NEUTRAL, NEUTRAL_DISARM, MANUAL = ("warn", "disarm", "hold", "surface", "neutral",
                                                                "neutral_disarm", "manual")


@dataclass(frozen=True)
class FailsafeConfig:
    """Defaults of the failsafe parameters (ArduSub names in the comments)."""

    gcs_enable: int = FS_GCS_DISARM          # FS_GCS_ENABLE
    gcs_timeout_s: float = 5.0               # FS_GCS_TIMEOUT
    gcs_sysid: int = 255                     # SYSID_MYGCS: whose heartbeat counts
    pilot_input: int = FS_PILOT_INPUT_DISARM  # FS_PILOT_INPUT
    pilot_timeout_s: float = 3.0             # FS_PILOT_TIMEOUT
    leak_enable: int = FS_LEAK_WARN_ONLY     # FS_LEAK_ENABLE
    batt_low_mah: float = 0.0                # BATT_LOW_MAH (0: off)
    batt_low_act: int = BATT_ACTION_NONE     # BATT_FS_LOW_ACT
    batt_crt_mah: float = 0.0                # BATT_CRT_MAH (0: off)
    batt_crt_act: int = BATT_ACTION_NONE     # BATT_FS_CRT_ACT


@dataclass(frozen=True)
class Trip:
    """One failsafe firing: its kind, the action to apply and the STATUSTEXT (severity as MAV_SEVERITY name).

    disarm_if_refused: disarm when the action's mode change is refused (ArduSub's GCS failsafe does; its
    leak and battery failsafes only ask for SURFACE).
    """

    kind: str
    action: str
    text: str
    severity: str = "CRITICAL"
    disarm_if_refused: bool = True


@dataclass(slots=True)
class FailsafeInputs:
    """What the monitor looks at (SI units, simulated seconds); the autopilot updates one instance in place."""

    now_s: float = 0.0
    armed: bool = False
    depth_m: float = 0.0
    depth_healthy: bool = True
    leak: bool = False
    remaining_mah: float = math.inf
    voltage_v: float = 0.0
    consumed_mah: float = 0.0
    ekf_velocity: float = 0.0     # the estimator's velocity and compass test ratios (EKF_STATUS_REPORT)
    ekf_compass: float = 0.0
    enclosure_pa: float = 101325.0   # the board barometer inside the enclosure (SCALED_PRESSURE)
    enclosure_c: float = 15.0


_GCS_ACTIONS = {FS_GCS_WARN_ONLY: WARN, FS_GCS_DISARM: DISARM, FS_GCS_HOLD: HOLD, FS_GCS_SURFACE: SURFACE}
_BATT_ACTIONS = {BATT_ACTION_NONE: WARN, BATT_ACTION_WARN: WARN, BATT_ACTION_DISARM: DISARM,
                 BATT_ACTION_SURFACE: SURFACE}


class FailsafeMonitor:
    """Latches ArduSub's failsafe flags; `active` (any set) makes HEARTBEAT.system_status CRITICAL."""

    def __init__(self) -> None:
        self.active: set[str] = set()
        self.gcs_last_seen_s: float | None = None
        self.pilot_last_seen_s: float | None = None
        self._gcs_last_warn_s = -math.inf
        self._leak_last_warn_s = -math.inf
        self._under_voltage_since: dict[str, float] = {}  # battery level -> when the voltage fell under its limit
        self._ekf_good_s = -math.inf
        self._ekf_last_warn_s = -math.inf
        self._enclosure_good_s: dict[str, float] = {}   # kind -> when its reading was last below its maximum
        self._enclosure_warn_s: dict[str, float] = {}

    def gcs_heartbeat(self, now_s: float) -> None:
        """A heartbeat from our GCS (SYSID_MYGCS) arrived."""
        self.gcs_last_seen_s = now_s

    def pilot_input(self, now_s: float) -> None:
        """A MANUAL_CONTROL from our GCS arrived."""
        self.pilot_last_seen_s = now_s

    def check(self, x: FailsafeInputs, p: dict[str, float]) -> list[Trip]:
        """Every failsafe that fires now, given the parameter values p (by name); ArduSub runs these at 3-10 Hz."""
        trips: list[Trip] = []
        self._check_gcs(x, p, trips)
        self._check_pilot(x, p, trips)
        self._check_sensor(x, trips)
        self._check_leak(x, p, trips)
        self._check_depth(x, p, trips)
        self._check_battery(x, p, trips)
        self._check_ekf(x, p, trips)
        self._check_enclosure(x, "internal_pressure", x.enclosure_pa, p["FS_PRESS_ENABLE"], p["FS_PRESS_MAX"],
                              "Internal pressure critical!", trips)
        self._check_enclosure(x, "internal_temperature", x.enclosure_c, p["FS_TEMP_ENABLE"], p["FS_TEMP_MAX"],
                              "Internal temperature critical!", trips)
        return trips

    def _check_ekf(self, x: FailsafeInputs, p: dict[str, float], trips: list[Trip]) -> None:
        """Sub::failsafe_ekf_check: the compass or velocity ratio at or past FS_EKF_THRESH for EKF_BAD_S solid
        latches it once ("EKF bad", at most every EKF_WARN_PERIOD_S), disarming with FS_EKF_ACTION 2."""
        action, threshold = int(p["FS_EKF_ACTION"]), p["FS_EKF_THRESH"]
        if action == 0 or (x.ekf_compass < threshold and x.ekf_velocity < threshold):
            self._ekf_good_s = x.now_s
            self.active.discard("ekf")
            return
        if x.now_s < self._ekf_good_s + EKF_BAD_S:
            self.active.discard("ekf")
            return
        if "ekf" in self.active:
            return
        self.active.add("ekf")
        warn = x.now_s > self._ekf_last_warn_s + EKF_WARN_PERIOD_S
        if warn:
            self._ekf_last_warn_s = x.now_s
        if warn or action == 2:
            trips.append(Trip("ekf", DISARM if action == 2 else WARN, "EKF bad" if warn else "", "WARNING"))

    def _check_enclosure(self, x: FailsafeInputs, kind: str, reading: float, enable: float, maximum: float,
                         text: str, trips: list[Trip]) -> None:
        """Sub::failsafe_internal_pressure_check (and _temperature_): disabled, nothing changes (a latched flag
        stays, as in ArduSub); below the maximum clears it; above it for ENCLOSURE_BAD_S sets it (CRITICAL) and
        warns ENCLOSURE_WARN_PERIOD_S after the last good reading, then every ENCLOSURE_WARN_PERIOD_S."""
        if int(enable) == 0:
            return
        if reading < maximum:
            self._enclosure_good_s[kind] = self._enclosure_warn_s[kind] = x.now_s
            self.active.discard(kind)
            return
        good = self._enclosure_good_s.setdefault(kind, x.now_s)
        if x.now_s > good + ENCLOSURE_BAD_S:
            self.active.add(kind)
        warned = self._enclosure_warn_s.setdefault(kind, x.now_s)
        if kind in self.active and x.now_s > warned + ENCLOSURE_WARN_PERIOD_S:
            self._enclosure_warn_s[kind] = x.now_s
            trips.append(Trip(kind, WARN, text, "WARNING"))

    def _check_gcs(self, x: FailsafeInputs, p: dict[str, float], trips: list[Trip]) -> None:
        enable = int(p["FS_GCS_ENABLE"])
        if enable == FS_GCS_DISABLED or self.gcs_last_seen_s is None:
            self.active.discard("gcs")
            return
        if x.now_s - self.gcs_last_seen_s < p["FS_GCS_TIMEOUT"]:
            self.active.discard("gcs")
            return
        if x.now_s - self._gcs_last_warn_s > GCS_WARN_PERIOD_S:
            self._gcs_last_warn_s = x.now_s
            trips.append(Trip("gcs_warning", WARN, f"MYGCS: {int(p['SYSID_MYGCS'])}, heartbeat lost", "WARNING"))
        if "gcs" in self.active or not x.armed:
            return
        self.active.add("gcs")
        action = _GCS_ACTIONS[enable]
        trips.append(Trip("gcs", action, f"GCS failsafe: {action}"))

    def _check_pilot(self, x: FailsafeInputs, p: dict[str, float], trips: list[Trip]) -> None:
        mode = int(p["FS_PILOT_INPUT"])
        if mode == FS_PILOT_INPUT_DISABLED or self.pilot_last_seen_s is None:
            self.active.discard("pilot_input")
            return
        if x.now_s - self.pilot_last_seen_s < p["FS_PILOT_TIMEOUT"]:
            self.active.discard("pilot_input")
            return
        if "pilot_input" in self.active:
            return
        self.active.add("pilot_input")
        trips.append(Trip("pilot_input", NEUTRAL_DISARM if mode == FS_PILOT_INPUT_DISARM else NEUTRAL,
                          "Lost manual control"))

    def _check_sensor(self, x: FailsafeInputs, trips: list[Trip]) -> None:
        if x.depth_healthy:
            self.active.discard("sensor")
            return
        if "sensor" in self.active:
            return
        self.active.add("sensor")
        trips.append(Trip("sensor", MANUAL, "Depth sensor error!"))

    def _check_leak(self, x: FailsafeInputs, p: dict[str, float], trips: list[Trip]) -> None:
        """Sub::failsafe_leak_check: latch on water (armed or not), warn every 20 s, surface once if armed and 2."""
        enable = int(p["FS_LEAK_ENABLE"])
        if not x.leak or enable == FS_LEAK_DISABLED:
            self.active.discard("leak")
            return
        first = "leak" not in self.active
        warn_due = x.now_s - self._leak_last_warn_s > LEAK_WARN_PERIOD_S
        if not (first or warn_due):
            return
        if warn_due:
            self._leak_last_warn_s = x.now_s
        self.active.add("leak")
        surface = first and enable == FS_LEAK_SURFACE and x.armed
        trips.append(Trip("leak" if first else "leak_warning", SURFACE if surface else WARN, "Leak Detected",
                          disarm_if_refused=False))

    def _check_depth(self, x: FailsafeInputs, p: dict[str, float], trips: list[Trip]) -> None:
        limit = p["FS_DEPTH_MAX"]
        if x.depth_m <= limit + DEPTH_LIMIT_MARGIN_M:
            self.active.discard("depth")
            return
        if "depth" in self.active or not x.armed:
            return
        self.active.add("depth")
        trips.append(Trip("depth", SURFACE, f"Depth limit {limit:g} m exceeded: surfacing"))

    def _check_battery(self, x: FailsafeInputs, p: dict[str, float], trips: list[Trip]) -> None:
        """AP_BattMonitor's levels: critical or low when the charge left is under BATT_CRT_MAH / BATT_LOW_MAH, or
        the voltage has been under BATT_CRT_VOLT / BATT_LOW_VOLT for BATT_LOW_TIMER s (0 turns a check off)."""
        if "battery_critical" in self.active:
            return
        for kind, level, mah_key, volt_key, act_key in (
                ("battery_critical", "critical", "BATT_CRT_MAH", "BATT_CRT_VOLT", "BATT_FS_CRT_ACT"),
                ("battery_low", "low", "BATT_LOW_MAH", "BATT_LOW_VOLT", "BATT_FS_LOW_ACT")):
            threshold, volts = p[mah_key], p[volt_key]
            if volts > 0.0 and x.voltage_v < volts:
                self._under_voltage_since.setdefault(kind, x.now_s)
            else:
                self._under_voltage_since.pop(kind, None)
            short = 0.0 < threshold and x.remaining_mah < threshold
            sagged = x.now_s - self._under_voltage_since.get(kind, math.inf) >= p["BATT_LOW_TIMER"]
            if kind in self.active or not (short or sagged) or not x.armed:
                continue
            self.active.add(kind)
            trips.append(Trip(kind, _BATT_ACTIONS[int(p[act_key])],
                              f"Battery 1 is {level} {x.voltage_v:.2f}V used {x.consumed_mah:.0f} mAh",
                              disarm_if_refused=False))  # Sub::handle_battery_failsafe only asks for SURFACE
            return
