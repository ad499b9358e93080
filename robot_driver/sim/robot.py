"""`SimRobot`: the MuJoCo backend behind the same `Robot` seam as the real Go1.

All MuJoCo work (physics, rendering) runs on one dedicated worker thread per robot: a GL
context must stay on one thread, and one thread also serialises physics and pictures without
locks. A skill runs in small chunks of sim time; between chunks the event loop is free, a stop
flag is checked every control tick, live frames are handed to the caller and, with
`realtime=True`, the loop waits for the wall clock. Recorded skill seconds are sim seconds, so
they are identical paced or headless.
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from robot_driver.errors import NotConnectedError
from robot_driver.limits import SIM_BOUNDS, clamp_fields
from robot_driver.robot import GoalJudge, Robot, RobotState
from robot_driver.sim import robot_model as rm
from robot_driver.sim.course import Course, load_course
from robot_driver.sim.physics import SimWorld, Velocity
from robot_driver.sim.render import RGB, Depth, SimRenderer, View
from vlmpc_types import (
    CameraIntrinsics,
    ExecutionResult,
    Gait,
    Magnitude,
    Observation,
    Pose,
    Skill,
    SkillCommand,
)

log = logging.getLogger(__name__)
T = TypeVar("T")

MOVED_DISTANCE, MOVED_YAW = 0.05, 0.05  # below both, a skill "did not move" the robot
CHUNK_S = 0.1  # sim seconds per worker call while paced or rendering live frames
# With neither, nothing waits between chunks (the stop flag is read every control tick):
# longer chunks save event-loop round trips, a tenth of a headless trial's CPU at 0.1 s.
HEADLESS_CHUNK_S = 0.5
# Sim seconds between the frames a goal judge sees during a skill: the D435's 15 fps would
# cost a head render every 67 ms of sim time; 10 per second keeps a Walk's overshoot under
# its speed x 0.1 s (6 cm for Walk Large) at two thirds of the renders.
GOAL_JUDGE_PERIOD_S = 0.1


@dataclass(frozen=True, slots=True)
class LiveFrame:
    """A picture rendered while a skill runs (for dashboards)."""

    rgb: RGB
    view: str
    sim_time: float
    pose: Pose


@dataclass(frozen=True, slots=True)
class Motion:
    """What one `move` did: the pose after it, the sim seconds run, the body over its support."""

    pose: Pose
    seconds: float
    sim_time: float
    #: Trunk centre above the surface it stands on (`robot_model.DEFAULT_HEIGHT` when walking).
    height: float
    posture: str
    contacts: frozenset[str]


class SimRobot(Robot):
    """A simulated Go1 on a course (shipped name, file path, or a placed `Course`).

    `seed` drives the course randomisation and decoration through one injected RNG (pass `rng`
    to inject your own); `randomize=False` gives the nominal layout. `live_fps` > 0 renders the
    `live_view` camera that often (per sim second) during skills: `on_frame` is called on the
    event loop with each frame and `latest_frame()` returns the newest.
    """

    name = "sim"
    physical = False

    def __init__(
        self,
        course: str | Path | Course,
        seed: int = 0,
        *,
        rng: np.random.Generator | None = None,
        randomize: bool = True,
        realtime: bool = False,
        head_size: tuple[int, int] = (320, 240),
        view_size: tuple[int, int] = (480, 360),
        shadows: bool = False,
        live_fps: float = 0.0,
        live_view: View = "head",
        on_frame: Callable[[LiveFrame], None] | None = None,
        stop_at_goal: bool = True,
        body: rm.Body = rm.GO1,
    ) -> None:
        self.seed = seed
        #: the robot it stands in for: its size and how high its walk steps (robot_model.Body)
        self.body = body
        self._rng = rng if rng is not None else np.random.default_rng(seed)
        if isinstance(course, Course):
            self.course = course
        else:
            self.course = (
                load_course(course, seed=seed, rng=self._rng)
                if randomize
                else (load_course(course))
            )
        self.realtime = realtime
        self.head_size, self.view_size, self.shadows = head_size, view_size, shadows
        self.live_fps, self.live_view, self.on_frame = live_fps, live_view, on_frame
        self.stop_at_goal = stop_at_goal
        self._world: SimWorld | None = None
        self._renderer: SimRenderer | None = None
        self._executor: ThreadPoolExecutor | None = None
        self._stop = threading.Event()
        self._moving = False
        self._skills = 0
        self._latest: LiveFrame | None = None
        self._goal_reached = False
        self._goal_judge: GoalJudge | None = None

    def judge_goal_during_skills(self, judge: GoalJudge | None) -> bool:
        self._goal_judge = judge
        return True

    # --- lifecycle ---------------------------------------------------------------------------
    async def connect(self) -> None:
        if self._executor is not None:
            return
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="vlmpc-sim")
        await self._call(self._build)

    def _build(self) -> None:
        self._world = SimWorld(self.course, self._rng, self.body.shape)
        self._renderer = SimRenderer(self._world, self.head_size, self.view_size, self.shadows)
        log.info("sim course %s (seed %s) ready", self.course.name, self.seed)

    async def close(self) -> None:
        if self._executor is None:
            return
        self._stop.set()
        # From here renders fail (NotConnectedError) instead of opening a GL context anew.
        renderer, self._renderer = self._renderer, None
        if renderer is not None:
            await self._call(renderer.close)
        self._executor.shutdown(wait=True)
        self._executor, self._world, self._renderer = None, None, None

    async def _call(self, fn: Callable[..., T], *args: Any) -> T:
        if self._executor is None:
            raise NotConnectedError("SimRobot used before connect() or after close()")
        return await asyncio.get_running_loop().run_in_executor(self._executor, fn, *args)

    def _require(self) -> tuple[SimWorld, SimRenderer]:
        if self._world is None or self._renderer is None:
            raise NotConnectedError("SimRobot used before connect() or after close()")
        return self._world, self._renderer

    # --- motion ------------------------------------------------------------------------------
    @staticmethod
    def clamp(
        command: SkillCommand, body: rm.Body = rm.GO1
    ) -> tuple[SkillCommand, rm.Posture, tuple[str, ...]]:
        """The command this backend applies, its posture, and the names of clamped fields."""
        posture, height_clamped = rm.Posture.from_command(command, body)
        changes = clamp_fields(command, SIM_BOUNDS)
        clamped = tuple(changes)
        if height_clamped:
            changes["body_height"] = posture.height - rm.DEFAULT_HEIGHT
            clamped += ("body_height",)
        return command.with_changes(**changes), posture, clamped

    async def execute(self, command: SkillCommand) -> ExecutionResult:
        """Run one skill for its duration in physics; cancellation stops the robot at once."""
        world, _ = self._require()
        applied, posture, clamped = self.clamp(command, self.body)
        self._stop.clear()
        before = world.pose()
        world.posture = posture
        world.command = Velocity(applied.vx, applied.vy, applied.yaw_speed)
        self._moving = True
        seconds, stopped, goal, contacts = 0.0, False, False, set[str]()
        wall_start, frame_every = time.monotonic(), 1.0 / self.live_fps if self.live_fps else 0.0
        next_frame = 0.0
        headless = not self.realtime and not frame_every
        chunk = HEADLESS_CHUNK_S if headless else min(CHUNK_S, frame_every or CHUNK_S)
        judge, seen = self._goal_judge, False
        if judge is not None:
            chunk = min(chunk, GOAL_JUDGE_PERIOD_S)
        try:
            # The truth ends a skill only where the referee decides (`stop_at_goal`); with the
            # goal detector deciding, only what the judge sees does.
            ended = False
            while seconds < applied.duration - 1e-9 and not stopped and not ended and not seen:
                step = min(chunk, applied.duration - seconds)
                want_frame = bool(frame_every) and seconds + step >= next_frame - 1e-9
                report, frame = await self._call(self._chunk, step, want_frame)
                seconds += report.seconds
                stopped, goal = report.stopped, goal or report.goal_reached
                ended = goal and self.stop_at_goal
                contacts |= report.contacts
                if judge is not None and not stopped and not ended:
                    seen = await self._call(self._judged, judge)
                if frame is not None:
                    next_frame += frame_every
                    self._latest = frame
                    if self.on_frame is not None:
                        self.on_frame(frame)
                if self.realtime:
                    await asyncio.sleep(max(0.0, wall_start + seconds - time.monotonic()))
        except asyncio.CancelledError:
            self._stop.set()
            if self._executor is not None:
                self._executor.submit(world.hold)
            self._moving = False
            raise
        finally:
            self._skills += 1
        await self._call(world.hold)
        self._moving = False
        after = world.pose()
        self._goal_reached = self._goal_reached or goal
        moved = (
            before.distance_to(after) > MOVED_DISTANCE
            or abs(before.yaw_change_to(after)) > MOVED_YAW
        )
        return ExecutionResult(
            applied=applied,
            seconds=round(seconds, 6),
            pose_before=before,
            pose_after=after,
            stopped=stopped or seen,
            moved=moved,
            goal_reached=goal,
            clamped=clamped,
            info={
                "goal_seen": seen,
                "contacts": sorted(contacts),
                "posture": posture.name,
                "support_height": round(world.support, 4),
                "goal_distance": round(world.goal_distance(), 4),
                "sim_time": round(world.time, 6),
            },
        )

    def _judged(self, judge: GoalJudge) -> bool:
        """Show the judge the head camera now (worker thread); stand still where it sees the
        goal reached."""
        world, renderer = self._require()
        if not judge(self._observation(*renderer.head(True))):
            return False
        world.hold()
        return True

    def _chunk(self, seconds: float, want_frame: bool) -> tuple[Any, LiveFrame | None]:
        world, renderer = self._require()
        report = world.run(seconds, self._stop, self.stop_at_goal)
        if report.stopped:
            world.hold()
        frame = None
        if want_frame:
            frame = LiveFrame(
                renderer.view(self.live_view), self.live_view, world.time, world.pose()
            )
        return report, frame

    async def move(
        self,
        seconds: float,
        vx: float = 0.0,
        vy: float = 0.0,
        yaw_speed: float = 0.0,
        *,
        gait: Gait = Gait.TROT,
        body_height: float = 0.0,
    ) -> Motion:
        """Hold a body-frame velocity command with a gait and body height for `seconds`.

        The per-tick seam for stand-ins that stream commands instead of whole skills (the Go1
        emulator): whole control ticks of sim time on the worker thread, the limits and
        postures of `execute`, no goal stop, not counted as a skill. Keep `seconds` to a few
        ticks: other calls on the worker (renders) wait while it runs.
        """
        self._require()
        command = SkillCommand(
            Skill.WALK, Magnitude.SMALL, vx, vy, yaw_speed, gait, body_height, 0.0
        )
        applied, posture, _ = self.clamp(command, self.body)
        velocity = Velocity(applied.vx, applied.vy, applied.yaw_speed)
        self._moving = not velocity.zero
        return await self._call(self._move, seconds, velocity, posture)

    def _move(self, seconds: float, velocity: Velocity, posture: rm.Posture) -> Motion:
        world, _ = self._require()
        world.posture, world.command = posture, velocity
        report = world.run(seconds, None, stop_at_goal=False)
        pose = world.pose()
        return Motion(
            pose=pose,
            seconds=report.seconds,
            sim_time=world.time,
            height=pose.z - world.support,
            posture=posture.name,
            contacts=frozenset(report.contacts),
        )

    async def stop(self) -> None:
        """Stop now and stand still; safe before connect and after close."""
        self._stop.set()
        if self._executor is not None and self._world is not None:
            await self._call(self._world.hold)
        self._moving = False

    async def place(self, pose: Pose, posture: str = "walk") -> None:
        """Move the robot to a pose, standing still in a posture (tools, tests, examples)."""
        world, _ = self._require()
        await self._call(world.reset, pose, rm.POSTURES[posture])

    # --- perception --------------------------------------------------------------------------
    async def observe(self) -> Observation:
        """The head camera's RGB and depth, the true pose, and the camera's height and pitch."""
        _, renderer = self._require()
        return self._observation(*await self._call(renderer.head, True))

    def _observation(
        self, rgb: RGB, depth: Depth | None, intrinsics: CameraIntrinsics
    ) -> Observation:
        world, _ = self._require()
        return Observation(
            rgb=rgb,
            timestamp=time.time(),
            step=self._skills,
            depth=depth,
            pose=world.pose(),
            intrinsics=intrinsics,
            extras={
                "backend": "sim",
                "course": self.course.name,
                "sim_time": round(world.time, 6),
                "posture": world.posture.name,
                "goal_distance": round(world.goal_distance(), 4),
                "goal_reached": world.goal_distance() <= self.course.success_radius,
            },
        )

    async def head(self, depth: bool = True) -> tuple[RGB, Depth | None, CameraIntrinsics]:
        """The head camera's RGB, depth (if asked) and intrinsics now (for camera streams)."""
        _, renderer = self._require()
        return await self._call(renderer.head, depth)

    async def render(self, view: View) -> RGB:
        """A chase, overhead or head picture on demand (for dashboards and tools)."""
        _, renderer = self._require()
        return await self._call(renderer.view, view)

    async def map_image(self, with_robot: bool = True) -> RGB:
        """The overhead map with start, goal, obstacle names and (optionally) the robot."""
        world, renderer = self._require()
        return await self._call(renderer.map_image, world.pose() if with_robot else None)

    def latest_frame(self) -> LiveFrame | None:
        return self._latest

    def course_info(self) -> dict[str, Any]:
        """JSON-able course metadata: start, goal and radius, obstacle footprints, bounds."""
        return self.course.to_dict()

    def pose(self) -> Pose:
        world, _ = self._require()
        return world.pose()

    def state(self) -> RobotState:
        detail: dict[str, Any] = {
            "course": self.course.name,
            "seed": self.seed,
            "skills": self._skills,
        }
        if self._world is not None:
            p = self._world.pose()
            detail.update(
                pose={"x": p.x, "y": p.y, "yaw": p.yaw},
                sim_time=self._world.time,
                posture=self._world.posture.name,
                goal_reached=self._goal_reached,
                goal_distance=self._world.goal_distance(),
            )
        return RobotState(connected=self._executor is not None, moving=self._moving, detail=detail)
