"""The figures a health view shows of a Go1: link, battery (BMS), posture (IMU) and mode.

Built only from what the link offers the service — `Go1Link.health()` (counters, rates, state
age) and `Go1Link.state` (the newest decoded HighState) — so it does not care whether the link
runs in this process or its own. Judging the figures against thresholds is the server's job.
"""

from __future__ import annotations

import math

from robot_driver.go1.codec import Bms, HighState, Mode
from robot_driver.go1.link import LinkHealth
from robot_driver.link.figures import RobotFigures

#: A Go1's figures are every robot's (robot_driver/link/figures.py).
Go1Figures = RobotFigures


def battery_voltage(bms: Bms) -> float:
    """Pack voltage: the sum of the cell voltages the BMS reports (unused slots read 0)."""
    return sum(mv for mv in bms.cell_mv if mv > 0) / 1000.0


def mode_name(mode: int) -> str:
    try:
        return Mode(mode).name.lower()
    except ValueError:
        return f"mode {mode}"


def go1_figures(health: LinkHealth, state: HighState | None, state_timeout: float) -> Go1Figures:
    """The figures of one link reading; the link is up when its newest state is fresh."""
    age = health.state_age
    up = state is not None and age is not None and age <= state_timeout
    if state is None:
        return Go1Figures(
            link_up=False,
            command_rate_hz=health.send_rate_hz,
            state_rate_hz=health.receive_rate_hz,
            state_age=age,
            battery_soc=None,
            battery_voltage=None,
            battery_current_a=None,
            roll_deg=None,
            pitch_deg=None,
            mode=None,
            mode_name=None,
        )
    roll, pitch, _ = state.imu.rpy
    return Go1Figures(
        link_up=up,
        command_rate_hz=health.send_rate_hz,
        state_rate_hz=health.receive_rate_hz,
        state_age=age,
        battery_soc=state.bms.soc,
        battery_voltage=round(battery_voltage(state.bms), 3),
        battery_current_a=state.bms.current_ma / 1000.0,
        roll_deg=math.degrees(roll),
        pitch_deg=math.degrees(pitch),
        mode=state.mode,
        mode_name=mode_name(state.mode),
    )
