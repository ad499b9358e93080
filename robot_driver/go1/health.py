"""The figures a health view shows of a Go1: link, battery (BMS), posture (IMU) and mode.

Built only from what the link offers the service — `Go1Link.health()` (counters, rates, state
age) and `Go1Link.state` (the newest decoded HighState) — so it does not care whether the link
runs in this process or its own. Judging the figures against thresholds is the server's job.
"""

from __future__ import annotations

from robot_driver.go1.codec import Bms, HighState, Mode
from robot_driver.go1.link import LinkHealth
from robot_driver.link.figures import RobotFigures, StateReading, link_figures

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
    if state is None:
        return link_figures(health, state_timeout, None)
    bms = state.bms
    reading = StateReading(
        bms.soc,
        round(battery_voltage(bms), 3),
        bms.current_ma / 1000.0,
        state.imu.rpy,
        state.mode,
        mode_name(state.mode),
    )
    return link_figures(health, state_timeout, reading)
