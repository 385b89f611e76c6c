"""The vehicle's STATUSTEXTs as a ground station keeps them: chunks joined, each stamped with vehicle time,
and what it said since or around a moment, the reason a refusal or a disarm carries."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2


@dataclass(frozen=True)
class StatusText:
    """One STATUSTEXT: vehicle time (s since boot, None if not yet known), MAV_SEVERITY and text."""

    time_s: float | None
    severity: int
    text: str

    @property
    def severity_name(self) -> str:
        return mavlink2.enums["MAV_SEVERITY"][self.severity].name.removeprefix("MAV_SEVERITY_")


def append_statustext(texts: list[StatusText], msg, time_s: float | None) -> None:
    """Add one STATUSTEXT message to texts; a continuation chunk (id and chunk_seq set) extends the last text."""
    text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
    previous = texts[-1] if texts else None
    if getattr(msg, "id", 0) and getattr(msg, "chunk_seq", 0) and previous is not None:
        texts[-1] = StatusText(previous.time_s, previous.severity, previous.text + text)
    else:
        texts.append(StatusText(time_s, msg.severity, text))


def reasons(texts: Sequence[StatusText]) -> list[StatusText]:
    """The texts that give a reason: severity WARNING or worse (a refusal's, a failsafe's)."""
    return [t for t in texts if t.severity <= mavlink2.MAV_SEVERITY_WARNING]


def said(texts: Sequence[StatusText]) -> str:
    """The texts as one reason, "; " between them."""
    return "; ".join(t.text for t in texts)


def said_near(texts: Sequence[StatusText], start: int, received_s: float | None, window_s: float) -> str:
    """What was said from texts[start] on, or within window_s of vehicle time before received_s."""
    def near(index: int, text: StatusText) -> bool:
        recent = received_s is not None and text.time_s is not None and text.time_s >= received_s - window_s
        return index >= start or recent

    return said([t for i, t in enumerate(texts) if near(i, t)])
