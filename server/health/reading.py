"""Reading a robot's health, and the pre-flight that opens a robot and judges it.

Only a robot on a link (`LinkedRobot`: the `go1`, `emulator`, `go2` and `go2-emulator`
backends) has a health view: its link through `LinkedRobot.figures()`, its camera through
`Camera.stats()`. Other robots (the sim, test fakes) have no pre-flight.
"""

from __future__ import annotations

import asyncio
import logging
from dataclasses import dataclass

from robot_driver.cameras.base import CameraStats
from robot_driver.errors import RobotError
from robot_driver.link.figures import RobotFigures
from robot_driver.link.robot import LinkedRobot
from robot_driver.robot import Robot
from server.errors import ConflictError
from server.health.checks import Check, blockers, go1_checks
from server.health.settings import HealthSettings

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Reading:
    """One look at a robot and its camera, with the errors met while opening them."""

    figures: RobotFigures | None
    camera: CameraStats | None
    camera_configured: bool
    state_timeout: float
    link_error: str | None = None
    camera_error: str | None = None
    #: the driver is in damping (its own e-stop, or one the link process kept from before)
    estopped: bool = False
    #: why the camera gives colour only, when that is the robot's nature (the Go2's head)
    colour_only_note: str | None = None

    def checks(self, settings: HealthSettings, method: str | None, in_trial: bool) -> list[Check]:
        return go1_checks(
            self.figures,
            self.camera,
            settings=settings,
            state_timeout=self.state_timeout,
            method=method,
            in_trial=in_trial,
            camera_configured=self.camera_configured,
            link_error=self.link_error,
            camera_error=self.camera_error,
            estopped=self.estopped,
            colour_only_note=self.colour_only_note,
        )


class PreflightError(ConflictError):
    """A physical robot failed its pre-flight: 409 naming each failed check."""

    def __init__(self, backend: str, failed: list[Check]) -> None:
        super().__init__(f"{backend} pre-flight failed: " + "; ".join(c.describe() for c in failed))
        self.failed = failed
        self.failed_checks = [c.as_dict() for c in failed]


def has_health(robot: Robot) -> bool:
    return isinstance(robot, LinkedRobot)


def read(
    robot: LinkedRobot, link_error: str | None = None, camera_error: str | None = None
) -> Reading:
    """The robot's figures now (no I/O: the link and the camera keep their newest values)."""
    driver = robot.driver
    figures = None
    if link_error is None:
        figures = robot.figures()
        if not driver.connected:
            figures = None
            link_error = "not connected"
    camera = robot.camera
    stats = camera.stats() if camera is not None else None
    if camera_error is None and stats is not None and stats.error is not None:
        camera_error = stats.error
    return Reading(
        figures=figures,
        camera=stats,
        camera_configured=camera is not None,
        state_timeout=robot.state_timeout,
        link_error=link_error,
        camera_error=camera_error,
        estopped=driver.connected and driver.estopped,
        colour_only_note=robot.colour_only_note,
    )


async def open_and_read(robot: LinkedRobot, settings: HealthSettings) -> Reading:
    """Connect the link and start the camera at once (each failure kept, not raised), then read.

    Waits for the first state (the driver's connect) and for the camera's first frame, so
    battery, posture and depth are known when it returns.
    """

    async def link() -> str | None:
        try:
            await robot.driver.connect()
        except RobotError as exc:
            return str(exc)
        return None

    async def camera() -> str | None:
        if robot.camera is None:
            return None
        try:
            await robot.start_camera()
            await robot.camera.latest(
                settings.camera_max_age_s, first_frame_within=settings.first_frame_timeout_s
            )
        except RobotError as exc:
            return str(exc)
        return None

    # Side by side: a robot that is off fails both, and a refusal should not take their sum.
    link_error, camera_error = await asyncio.gather(link(), camera())
    return read(robot, link_error, camera_error)


async def preflight(
    robot: Robot, backend: str, settings: HealthSettings, method: str
) -> list[Check]:
    """Open `robot` and run the start checks; PreflightError (robot closed) if any is red.

    On success the robot stays connected: the episode's `connect()` then finds it open.
    """
    if not isinstance(robot, LinkedRobot):
        return []
    reading = await open_and_read(robot, settings)
    checks = reading.checks(settings, method, in_trial=False)
    failed = blockers(checks)
    if failed:
        log.warning("%s pre-flight failed: %s", backend, "; ".join(c.describe() for c in failed))
        await robot.close()
        raise PreflightError(backend, failed)
    return checks
