"""`Go1Robot`: the shared `LinkedRobot` (robot_driver/link/robot.py) over the Go1 driver and a
camera (RealSense on the real robot).

With the emulator's address and an OpenCV camera on the emulator's MJPEG stream it is the
`emulator` backend: the same driver code path, with no hardware.
"""

from __future__ import annotations

from robot_driver.cameras.base import DEFAULT_MAX_AGE, Camera
from robot_driver.go1.driver import Go1Driver
from robot_driver.go1.health import go1_figures
from robot_driver.go1.settings import Go1Settings
from robot_driver.link.figures import RobotFigures
from robot_driver.link.robot import LinkedRobot


class Go1Robot(LinkedRobot):
    """A Go1 over high-level UDP with a head camera."""

    name = "go1"
    driver: Go1Driver

    def __init__(
        self,
        settings: Go1Settings | None = None,
        camera: Camera | None = None,
        *,
        frame_max_age: float = DEFAULT_MAX_AGE,
        name: str = "go1",
        physical: bool = True,
    ) -> None:
        super().__init__(
            Go1Driver(settings),
            camera,
            frame_max_age=frame_max_age,
            name=name,
            physical=physical,
        )

    @property
    def state_timeout(self) -> float:
        return self.driver.settings.state_timeout

    def figures(self) -> RobotFigures:
        link = self.driver.link
        return go1_figures(link.health(), link.state, self.driver.settings.state_timeout)
