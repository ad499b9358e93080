"""The figures a health view shows of a Go2: link age and rates, battery from rt/lowstate's
`bms_state`, roll/pitch from rt/sportmodestate's `imu_state.rpy`, and the sport mode.

Built only from what the link offers the service (`Go2Link.health()` and `Go2Link.state`), in
the shape every robot's health view has (`RobotFigures`); judging them is the server's job.
"""

from __future__ import annotations

import math

from robot_driver.go2.link import Go2LinkHealth
from robot_driver.go2.link_state import Go2State
from robot_driver.link.figures import RobotFigures

#: SportModeState_.mode as Unitree's sport mode reports it (and the emulator).
MODES = {
    0: "idle",
    1: "balance_stand",
    2: "pose",
    3: "locomotion",
    5: "lie_down",
    6: "joint_lock",
    7: "damping",
    8: "recovery_stand",
    10: "sit",
}

#: The panel's depth note: the Go2's head has no depth camera.
COLOUR_ONLY = "the Go2 has no head depth camera; the offline planner runs colour-only (offline-rgb)"


def mode_name(mode: int) -> str:
    return MODES.get(mode, f"mode {mode}")


def go2_figures(
    health: Go2LinkHealth, state: Go2State | None, state_timeout: float
) -> RobotFigures:
    """The figures of one link reading; the link is up when its newest state is fresh."""
    age = health.state_age
    up = state is not None and age is not None and age <= state_timeout
    if state is None:
        return RobotFigures(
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
    roll, pitch, _ = state.rpy
    return RobotFigures(
        link_up=up,
        command_rate_hz=health.send_rate_hz,
        state_rate_hz=health.receive_rate_hz,
        state_age=age,
        battery_soc=state.soc,
        battery_voltage=state.voltage,
        battery_current_a=None if state.current_ma is None else state.current_ma / 1000.0,
        roll_deg=math.degrees(roll),
        pitch_deg=math.degrees(pitch),
        mode=state.mode,
        mode_name=mode_name(state.mode),
    )
