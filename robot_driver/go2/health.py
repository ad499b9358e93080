"""The figures a health view shows of a Go2: link age and rates, battery from rt/lowstate's
`bms_state`, roll/pitch from rt/sportmodestate's `imu_state.rpy`, and the sport mode.

Built only from what the link offers the service (`Go2Link.health()` and `Go2Link.state`), in
the shape every robot's health view has (`RobotFigures`); judging them is the server's job.
"""

from __future__ import annotations

from robot_driver.go2.link import Go2LinkHealth
from robot_driver.go2.link_state import Go2State
from robot_driver.link.figures import RobotFigures, StateReading, link_figures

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
    if state is None:
        return link_figures(health, state_timeout, None)
    current = None if state.current_ma is None else state.current_ma / 1000.0
    reading = StateReading(
        state.soc, state.voltage, current, state.rpy, state.mode, mode_name(state.mode)
    )
    return link_figures(health, state_timeout, reading)
