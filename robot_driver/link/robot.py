"""`LinkedRobot`: the `Robot` seam over a robot's link driver and a camera (Go1, Go2).

The runner uses it exactly as it uses the sim: execute a skill, observe, stop. A robot kind
subclasses it with its driver (`Go1Driver` over UDP, `Go2Driver` over DDS) and the health
figures it reads from its link (`figures()`, for the server's checks, pre-flight and guard).

A skill is open-loop, but a camera that is lost while it runs (its error event) stops the robot
at once and fails the skill with the camera's error. A camera that merely freezes is caught by
the frame-age check at the next observation: a timer mid-skill would also fire on a busy event
loop and stop healthy skills.
"""

from __future__ import annotations

import abc
import asyncio
import logging
import time
from collections.abc import Callable
from typing import Any, Protocol

from robot_driver.cameras.base import DEFAULT_MAX_AGE, Camera
from robot_driver.errors import CameraError, NotConnectedError, RobotError
from robot_driver.link.figures import RobotFigures
from robot_driver.robot import Robot, RobotState
from vlmpc_types import ExecutionResult, Observation, Pose, SkillCommand

log = logging.getLogger(__name__)


class HasDict(Protocol):
    def as_dict(self) -> dict[str, Any]: ...


class LinkedDriver(Protocol):
    """What a robot's link driver offers its `LinkedRobot`."""

    @property
    def connected(self) -> bool: ...

    @property
    def moving(self) -> bool: ...

    @property
    def estopped(self) -> bool: ...

    async def connect(self) -> None: ...

    async def close(self) -> None: ...

    async def execute(self, command: SkillCommand) -> ExecutionResult: ...

    async def stop(self) -> None: ...

    async def estop(self) -> None: ...

    def pose(self) -> Pose | None: ...

    def health(self) -> HasDict: ...

    def add_fault_listener(self, listener: Callable[[RobotError], None]) -> None: ...


class LinkedRobot(Robot):
    """A robot on its own link process, with a head camera."""

    physical = True
    #: said by the health panel's depth check when the robot's camera has no depth (Go2)
    colour_only_note: str | None = None

    def __init__(
        self,
        driver: LinkedDriver,
        camera: Camera | None = None,
        *,
        frame_max_age: float = DEFAULT_MAX_AGE,
        name: str = "robot",
        physical: bool = True,
    ) -> None:
        self.driver = driver
        self.camera = camera
        self.frame_max_age = frame_max_age
        self.name = name
        self.physical = physical
        self._step = 0
        self._camera_on = False

    @property
    @abc.abstractmethod
    def state_timeout(self) -> float:
        """The driver's state timeout (the health checks' link limit)."""

    @abc.abstractmethod
    def figures(self) -> RobotFigures:
        """The link's figures now (no I/O: the link keeps its newest values)."""

    async def connect(self) -> None:
        await self.driver.connect()
        try:
            await self.start_camera()
        except BaseException:
            await self.driver.close()
            raise

    async def start_camera(self) -> None:
        """Start the camera once (a pre-flight check may have started it before `connect`)."""
        if self.camera is not None and not self._camera_on:
            await self.camera.start()
            self._camera_on = True

    async def close(self) -> None:
        try:
            await self.driver.close()
        finally:
            if self.camera is not None:
                await self.camera.close()

    async def execute(self, command: SkillCommand) -> ExecutionResult:
        if self.camera is None:
            result = await self.driver.execute(command)
        else:
            result = await self._execute_watching(command, self.camera)
        self._step += 1
        return result

    async def _execute_watching(self, command: SkillCommand, camera: Camera) -> ExecutionResult:
        """The skill races the camera's loss; a loss cancels the skill, which stops the robot
        before the error propagates (so does the caller's cancellation)."""
        lost: asyncio.Future[CameraError] = asyncio.get_running_loop().create_future()
        if camera.error is not None:
            raise camera.error

        def on_loss(error: CameraError) -> None:
            if not lost.done():
                lost.set_result(error)

        camera.add_error_listener(on_loss)
        skill = asyncio.create_task(self.driver.execute(command), name=f"{self.name}-skill")
        try:
            first: set[asyncio.Future[Any]] = {skill, lost}
            await asyncio.wait(first, return_when=asyncio.FIRST_COMPLETED)
        finally:
            camera.remove_error_listener(on_loss)
            skill.cancel()
            await asyncio.gather(skill, return_exceptions=True)
        if lost.done() and skill.cancelled():
            raise lost.result()
        lost.cancel()
        return skill.result()

    async def stop(self) -> None:
        await self.driver.stop()

    def add_fault_listener(self, listener: Callable[[RobotError], None]) -> None:
        self.driver.add_fault_listener(listener)

    async def estop(self) -> None:
        await self.driver.estop()

    async def observe(self) -> Observation:
        """The newest camera frame (never older than `frame_max_age`) with the odometry pose."""
        if not self.driver.connected:
            raise NotConnectedError(f"{self.name} is not connected")
        if self.camera is None:
            raise CameraError(f"{self.name}: no camera configured")
        frame = await self.camera.latest(self.frame_max_age)
        return Observation(
            rgb=frame.rgb,
            depth=frame.depth,
            timestamp=frame.wall_time,
            step=self._step,
            pose=self.driver.pose(),
            intrinsics=frame.intrinsics,
            extras={"frame_age": time.monotonic() - frame.captured_at, "camera": self.camera.name},
        )

    def state(self) -> RobotState:
        health = self.driver.health()
        detail = health.as_dict()
        detail["estopped"] = self.driver.estopped
        pose = self.driver.pose()
        if pose is not None:
            detail["pose"] = {"x": pose.x, "y": pose.y, "yaw": pose.yaw, "z": pose.z}
        if self.camera is not None and self.camera.error is not None:
            detail["camera_error"] = str(self.camera.error)
        return RobotState(connected=self.driver.connected, moving=self.driver.moving, detail=detail)
