"""What the Go2's link forwards to its controller: one `Go2State` per `rt/sportmodestate`
sample, with the newest `rt/lowstate`'s battery, as compact JSON (the full samples stay in the
link process: the controller needs the pose, attitude, mode and battery, not the feet)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import Any

from robot_driver.go2.idl import LowState_, SportModeState_


@dataclass(frozen=True, slots=True)
class Go2State:
    """One reading of the robot, as its link received it."""

    #: odometry (x, y, z) in metres, from rt/sportmodestate
    position: tuple[float, float, float]
    #: roll, pitch, yaw in radians (imu_state.rpy)
    rpy: tuple[float, float, float]
    velocity: tuple[float, float, float]
    yaw_speed: float
    mode: int
    gait_type: int
    body_height: float
    error_code: int
    #: battery state of charge in percent; None before the first rt/lowstate
    soc: int | None = None
    #: battery current in mA (negative: discharging)
    current_ma: int | None = None
    #: pack voltage in volts (`power_v`, or the cell sum when that reads 0)
    voltage: float | None = None
    #: seconds between the newest lowstate and this state (None: no lowstate yet)
    low_lag: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _floats(values: Any) -> tuple[float, float, float]:
    a, b, c = (float(v) for v in list(values)[:3])
    return a, b, c


def state_of(sport: SportModeState_, low: LowState_ | None, lag: float | None) -> Go2State:
    bms = None if low is None else low.bms_state
    voltage: float | None = None
    if low is not None:
        cells = sum(v for v in low.bms_state.cell_vol if v > 0) / 1000.0
        voltage = round(float(low.power_v) or cells, 3)
    return Go2State(
        position=_floats(sport.position),
        rpy=_floats(sport.imu_state.rpy),
        velocity=_floats(sport.velocity),
        yaw_speed=float(sport.yaw_speed),
        mode=int(sport.mode),
        gait_type=int(sport.gait_type),
        body_height=float(sport.body_height),
        error_code=int(sport.error_code),
        soc=None if bms is None else int(bms.soc),
        current_ma=None if bms is None else int(bms.current),
        voltage=voltage,
        low_lag=lag,
    )


def state_bytes(
    sport: SportModeState_, low: LowState_ | None, low_at: float | None, now: float
) -> bytes:
    lag = None if low_at is None else now - low_at
    return json.dumps(state_of(sport, low, lag).as_dict(), separators=(",", ":")).encode()


def decode_state(packet: bytes) -> Go2State:
    data = json.loads(packet)
    for name in ("position", "rpy", "velocity"):
        data[name] = tuple(data[name])
    return Go2State(**data)
