"""The figures a health view shows of a robot on a link: link, battery, posture and mode.

One shape for every robot (`go1_figures`, `go2_figures` say what their state reads and
`link_figures` builds it), so the server's checks, pre-flight and trial guard judge a Go1 and a
Go2 alike.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Protocol


class LinkRates(Protocol):
    """What every link's health offers: its packet rates and the newest state's age."""

    @property
    def send_rate_hz(self) -> float: ...

    @property
    def receive_rate_hz(self) -> float: ...

    @property
    def state_age(self) -> float | None: ...


@dataclass(frozen=True, slots=True)
class StateReading:
    """What a robot's newest state says, in the figures' units (roll, pitch, yaw in rad)."""

    battery_soc: int | None
    battery_voltage: float | None
    battery_current_a: float | None
    rpy: tuple[float, float, float]
    mode: int
    mode_name: str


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


def link_figures(
    health: LinkRates, state_timeout: float, reading: StateReading | None
) -> RobotFigures:
    """The figures of one link reading (`reading` None: no state yet); the link is up when its
    newest state is fresh."""
    age = health.state_age
    up = reading is not None and age is not None and age <= state_timeout
    return RobotFigures(
        link_up=up,
        command_rate_hz=health.send_rate_hz,
        state_rate_hz=health.receive_rate_hz,
        state_age=age,
        battery_soc=None if reading is None else reading.battery_soc,
        battery_voltage=None if reading is None else reading.battery_voltage,
        battery_current_a=None if reading is None else reading.battery_current_a,
        roll_deg=None if reading is None else math.degrees(reading.rpy[0]),
        pitch_deg=None if reading is None else math.degrees(reading.rpy[1]),
        mode=None if reading is None else reading.mode,
        mode_name=None if reading is None else reading.mode_name,
    )
