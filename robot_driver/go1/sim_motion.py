"""`SimMotion`: the emulator's motion model inside a MuJoCo course, so obstacles stop it.

The emulator calls `step(cmd, dt)` at its HighState rate (500 Hz) on the event loop; that must
never block, so `step` only records the newest command and returns the newest body. A task
of its own advances the `SimRobot` in wall-clock time, whole control ticks at a time, each
batch under the newest HighCmd: velocity, yaw speed, gait and body height, as the robot's
controller applies them. The sim's one worker thread also renders the head camera; while a
render runs the physics waits and then catches up (under the command current at that moment,
so a command change takes effect up to one render late — tens of ms on a CPU renderer).

HighState comes from the sim pose as a real Go1 reports it: odometry relative to where the
robot stood at start-up, body-frame velocity from the pose change, body height as the
controller's absolute height (its default 0.31 m when the sim walks at its default height).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
from dataclasses import replace

from robot_driver.errors import RobotError
from robot_driver.go1.codec import HighCmd, Mode
from robot_driver.go1.emulator import DAMPED_BODY_HEIGHT, DEFAULT_BODY_HEIGHT, Kinematics
from robot_driver.sim import Motion, SimRobot
from robot_driver.sim import robot_model as rm
from robot_driver.sim.physics import CONTROL_DT
from vlmpc_types import Gait, Pose

log = logging.getLogger(__name__)

#: Sim time behind the wall clock beyond this is dropped (the emulated robot froze), not run.
#: Catching up is cheap (a control tick costs ~0.15 ms), so only a long stall drops time.
MAX_CATCH_UP = 1.0
#: Modes that take HighCmd.bodyHeight (default stand, force stand, walking), as on the Go1.
HEIGHT_MODES = (Mode.IDLE, Mode.FORCE_STAND, Mode.WALK)
#: Modes in which the robot lies down (motors limp or position stand-down).
DOWN_MODES = (Mode.DAMPING, Mode.STAND_DOWN)
_GAITS = {int(g) for g in Gait}


def _gait(value: int) -> Gait:
    return Gait(value) if value in _GAITS else Gait.TROT


class SimMotion:
    """A `MotionModel` over a connected `SimRobot`; `start()` / `close()` run its sim task."""

    def __init__(self, robot: SimRobot) -> None:
        self.robot = robot
        self.body = Kinematics()
        #: Where the robot is in the course frame (the odometry origin is its start pose).
        self.world_pose: Pose | None = None
        #: Obstacles the robot touched in the latest batch of control ticks.
        self.contacts: frozenset[str] = frozenset()
        self.sim_seconds = 0.0
        #: of those, run under a command to walk or turn (what a skill's distance comes from)
        self.moving_seconds = 0.0
        self.dropped_seconds = 0.0
        #: Set after every batch of control ticks (clear it, then wait for the next one).
        self.advanced = asyncio.Event()
        self._cmd: HighCmd | None = None
        self._origin: Pose | None = None
        self._body_height = 0.0
        self._gait = Gait.TROT
        self._task: asyncio.Task[None] | None = None

    # the emulator's side -----------------------------------------------------------------------
    def step(self, cmd: HighCmd | None, dt: float) -> Kinematics:
        """Record the newest command (None: stand still); the sim task paces itself."""
        self._cmd = cmd
        if cmd is not None:
            self.body.mode, self.body.gait_type = cmd.mode, cmd.gait_type
            self.body.foot_raise_height = cmd.foot_raise_height
        return replace(self.body)

    # lifecycle ---------------------------------------------------------------------------------
    async def start(self) -> None:
        """Take the robot's pose as the odometry origin and start following commands."""
        if self._task is not None:
            return
        self._origin = self.world_pose = self.robot.pose()
        self._update(await self.robot.move(0.0), 0.0)
        self._task = asyncio.create_task(self._run(), name="go1-sim-motion")

    async def close(self) -> None:
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task

    async def __aenter__(self) -> SimMotion:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # the sim's side ----------------------------------------------------------------------------
    def command_args(self, cmd: HighCmd | None) -> tuple[float, float, float, Gait, float]:
        """(vx, vy, yaw_speed, gait, body-height delta) the sim holds for a command."""
        if cmd is not None:
            if cmd.mode in HEIGHT_MODES:
                self._body_height = cmd.body_height
                self._gait = _gait(cmd.gait_type)
            elif cmd.mode in DOWN_MODES:
                self._body_height = DAMPED_BODY_HEIGHT - DEFAULT_BODY_HEIGHT
            if cmd.mode == Mode.WALK:
                vx, vy = cmd.velocity
                return vx, vy, cmd.yaw_speed, self._gait, self._body_height
        return 0.0, 0.0, 0.0, self._gait, self._body_height

    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        clock = loop.time()
        while True:
            behind = loop.time() - clock
            if behind < CONTROL_DT:
                # Pacing to the wall clock, as the robot moves in real time.
                await asyncio.sleep(CONTROL_DT - behind)
                continue
            if behind > MAX_CATCH_UP:
                dropped = behind - CONTROL_DT
                self.dropped_seconds += dropped
                clock += dropped
                log.warning("sim %.3f s behind the wall clock; dropped %.3f s", behind, dropped)
                behind = CONTROL_DT
            seconds = math.floor(behind / CONTROL_DT + 1e-9) * CONTROL_DT
            vx, vy, yaw_speed, gait, height = self.command_args(self._cmd)
            try:
                motion = await self.robot.move(
                    seconds, vx, vy, yaw_speed, gait=gait, body_height=height
                )
            except RobotError as exc:
                # The sim went away under us: the emulated robot stands where it was.
                log.error("go1 sim motion ended: %s", exc)
                self.body.vx = self.body.vy = self.body.yaw_rate = 0.0
                return
            clock += seconds
            if vx or vy or yaw_speed:
                self.moving_seconds += motion.seconds
            self._update(motion, motion.seconds)

    def _update(self, motion: Motion, seconds: float) -> None:
        origin, previous = self._origin, self.world_pose
        assert origin is not None and previous is not None
        pose, b = motion.pose, self.body
        c0, s0 = math.cos(origin.yaw), math.sin(origin.yaw)
        dx, dy = pose.x - origin.x, pose.y - origin.y
        b.x, b.y = c0 * dx + s0 * dy, -s0 * dx + c0 * dy
        b.yaw = math.atan2(math.sin(pose.yaw - origin.yaw), math.cos(pose.yaw - origin.yaw))
        if seconds > 0:
            c, s = math.cos(pose.yaw), math.sin(pose.yaw)
            wx, wy = (pose.x - previous.x) / seconds, (pose.y - previous.y) / seconds
            b.vx, b.vy = c * wx + s * wy, -s * wx + c * wy
            b.yaw_rate = previous.yaw_change_to(pose) / seconds
        b.body_height = DEFAULT_BODY_HEIGHT + motion.height - rm.DEFAULT_HEIGHT
        self.world_pose, self.contacts = pose, motion.contacts
        self.sim_seconds += seconds
        self.advanced.set()
