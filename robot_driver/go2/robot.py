"""`Go2Robot`: the shared `LinkedRobot` (robot_driver/link/robot.py) over the Go2 driver and its
videohub camera. The same class is the `go2` backend (the robot on its wired interface) and
`go2-emulator` (the emulator's domain on `lo`)."""

from __future__ import annotations

from robot_driver.cameras.base import DEFAULT_MAX_AGE, Camera
from robot_driver.go2.driver import Go2Driver
from robot_driver.go2.health import COLOUR_ONLY, go2_figures
from robot_driver.go2.settings import Go2Settings
from robot_driver.link.figures import RobotFigures
from robot_driver.link.robot import LinkedRobot


class Go2Robot(LinkedRobot):
    """A Go2 in sport mode over DDS, with its front camera."""

    name = "go2"
    colour_only_note = COLOUR_ONLY
    driver: Go2Driver

    def __init__(
        self,
        settings: Go2Settings | None = None,
        camera: Camera | None = None,
        *,
        frame_max_age: float = DEFAULT_MAX_AGE,
        name: str = "go2",
        physical: bool = True,
    ) -> None:
        super().__init__(
            Go2Driver(settings),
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
        return go2_figures(link.health(), link.state, self.driver.settings.state_timeout)
