"""The figures a health view shows of a robot on a link: link, battery, posture and mode.

One shape for every robot (`go1_figures`, `go2_figures` build it from their link's health and
state), so the server's checks, pre-flight and trial guard judge a Go1 and a Go2 alike.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any


@dataclass(frozen=True, slots=True)
class RobotFigures:
    """One reading of a robot's health; None where no state has arrived yet."""

    #: the driver is connected and the newest state is younger than the state timeout
    link_up: bool
    command_rate_hz: float
    state_rate_hz: float
    state_age: float | None
    battery_soc: int | None
    battery_voltage: float | None
    battery_current_a: float | None
    roll_deg: float | None
    pitch_deg: float | None
    mode: int | None
    mode_name: str | None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
