"""The physics side of one trial: the compiled world, the commanded-base controller, contacts.

`SimWorld` is synchronous and single-threaded on purpose: `SimRobot` runs it in a worker
thread in small chunks and owns the locking. Control runs at 100 Hz (2 physics steps of 5 ms):
each tick casts support rays under the legs, sets the trunk and leg-block height targets for
the current posture, and turns the body-frame velocity command into world-frame servo targets.

The physics model is the course without its decoration (`world.physics_spec`); the renderer
compiles the full spec. The obstacles never move, so the rays are skipped where they can only
find the floor and reused while the body has not moved (`probes`).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field

import mujoco
import numpy as np

from robot_driver.sim import robot_model as rm
from robot_driver.sim.course import Course
from robot_driver.sim.probes import Clearance, ProbeCache
from robot_driver.sim.world import build_spec, physics_spec
from vlmpc_types import Pose

CONTROL_DT = 0.01
UP_REACH = 0.4  # m: a ceiling farther above the trunk than this never limits standing up
GAIT_PERIOD = 0.36  # s, a Go1 trot cycle
STEP_MARGIN = 0.01  # a surface this much above the step height is an obstacle, not support


@dataclass(slots=True)
class Velocity:
    """The body-frame command being held: forward, left, counter-clockwise."""

    vx: float = 0.0
    vy: float = 0.0
    yaw: float = 0.0

    @property
    def zero(self) -> bool:
        return self.vx == 0.0 and self.vy == 0.0 and self.yaw == 0.0


@dataclass(slots=True)
class RunReport:
    """What one `run` call did."""

    seconds: float
    stopped: bool
    goal_reached: bool
    contacts: set[str] = field(default_factory=set)


class SimWorld:
    """A compiled course with the robot in it, stepped by `run`.

    `spec` is the full course (what cameras see); `model` and `data` are its physics.
    """

    def __init__(
        self, course: Course, rng: np.random.Generator, shape: rm.Shape = rm.GO1_SHAPE
    ) -> None:
        self.course, self.shape = course, shape
        self.spec = build_spec(course, rng, shape)
        self.model = physics_spec(self.spec).compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._qpos = {n: m.joint(f"base_{n}").qposadr[0] for n in ("x", "y", "z", "yaw")}
        self._qvel = {n: m.joint(f"base_{n}").dofadr[0] for n in ("x", "y", "z", "yaw")}
        self._legs_q = m.joint("legs_z").qposadr[0]
        self._act = {n: m.actuator(n).id for n in ("vx", "vy", "vyaw", "z", "legs_z")}
        self._ctrl_order = list(self._act.values())
        self._trunk = m.body("trunk").id
        self._robot_bodies = {self._trunk, m.body("legs").id}
        self._robot_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] in self._robot_bodies}
        self._obstacle_of_geom = {
            g: m.body(m.geom_bodyid[g]).name.split("_", 2)[-1]
            for g in range(m.ngeom)
            if m.body(m.geom_bodyid[g]).name.startswith("ob_")
        }
        self._ray_group = np.array([1, 0, 1, 0, 0, 1], dtype=np.uint8)
        grid = [(x, y) for x in shape.support_xs for y in shape.support_ys]
        self._ray_grid = np.array(grid, dtype=np.float64)
        # body-frame unit rays for the last drop (they change only with it) and their z parts
        self._ray_drop, self._ray_body = math.nan, np.zeros((len(grid), 3))
        self._ray_down: list[float] = []
        self._ray_rot = np.eye(3)
        self._ray_vec = np.zeros((len(grid), 3))
        self._ray_origin = np.zeros(3)
        self._ray_dist = np.zeros(len(grid))
        self._ray_geom = np.zeros(len(grid), dtype=np.int32)
        self._up_grid = [(x, y) for x in shape.up_xs for y in shape.up_ys]
        self._support_reach, self._up_radius = shape.support_reach, shape.up_radius
        self._up_point, self._up_axis = np.zeros(3), np.array([0.0, 0.0, 1.0])
        self._up_geom = np.zeros(1, dtype=np.int32)
        self.target_z = 0.0
        self._substeps = round(CONTROL_DT / m.opt.timestep)
        self.posture = rm.WALK
        self.command = Velocity()
        self.support = 0.0
        self.phase = 0.0
        self.time = 0.0
        self._support_cache, self._ceiling_cache = ProbeCache(), ProbeCache()
        mujoco.mj_kinematics(m, self.data)
        self._clearance = Clearance(m, self.data, self._robot_bodies)
        self.reset(course.start)

    # --- state -------------------------------------------------------------------------------
    def reset(self, pose: Pose, posture: rm.Posture = rm.WALK) -> None:
        """Place the robot standing still at `pose` in `posture` (support found by rays)."""
        mujoco.mj_resetData(self.model, self.data)
        q = self.data.qpos
        q[self._qpos["x"]], q[self._qpos["y"]], q[self._qpos["yaw"]] = pose.x, pose.y, pose.yaw
        self.posture, self.command, self.support = posture, Velocity(), 0.0
        q[self._qpos["z"]] = 1.0  # cast the first support rays from above everything low
        mujoco.mj_kinematics(self.model, self.data)
        self.support = self._support(first=True)
        q[self._qpos["z"]] = self.target_z = self.support + posture.height
        q[self._legs_q] = self._legs_target()
        self._set_ctrl()
        mujoco.mj_forward(self.model, self.data)

    def pose(self) -> Pose:
        q = self.data.qpos
        yaw = math.atan2(math.sin(q[self._qpos["yaw"]]), math.cos(q[self._qpos["yaw"]]))
        return Pose(
            float(q[self._qpos["x"]]), float(q[self._qpos["y"]]), yaw, float(q[self._qpos["z"]])
        )

    def head_xy(self) -> tuple[float, float]:
        q = self.data.qpos
        x, y, yaw = float(q[self._qpos["x"]]), float(q[self._qpos["y"]]), q[self._qpos["yaw"]]
        hx, hy = self.shape.head_point
        c, s = math.cos(yaw), math.sin(yaw)
        return x + c * hx - s * hy, y + s * hx + c * hy

    def goal_distance(self) -> float:
        hx, hy = self.head_xy()
        return math.hypot(self.course.goal.x - hx, self.course.goal.y - hy)

    def speed(self) -> float:
        v = self.data.qvel
        return math.hypot(v[self._qvel["x"]], v[self._qvel["y"]]) + abs(v[self._qvel["yaw"]]) * 0.2

    # --- control -----------------------------------------------------------------------------
    def _legs_target(self) -> float:
        """Leg-block offset below the trunk that puts its bottom at support + step height."""
        return self.support + self.posture.step + self.shape.legs_half[2] - self.target_z

    def _trunk_target(self) -> float:
        """Support + posture height, but never rising into something overhead.

        A Go1 that crawled under a couch cannot stand up there; it stays as high as the couch
        lets it (and can walk or back out hunched). It never ducks by itself: entering under
        something still needs a crawl.
        """
        d = self.data
        x, y, z = d.xpos[self._trunk].tolist()
        desired = self.support + self.posture.height
        if desired <= z + 0.002:  # lowering or holding: nothing overhead can matter
            return desired
        if self._clearance.clear(x, y, self._up_radius):
            return desired
        yaw = float(d.qpos[self._qpos["yaw"]])
        cached = self._ceiling_cache.get(x, y, z, yaw, (desired,))
        if cached is None:
            cached = self._ceiling(desired)
            self._ceiling_cache.put(x, y, z, yaw, (desired,), cached)
        return cached

    def _ceiling(self, desired: float) -> float:
        """`desired`, or lower where the upward probes find something within `UP_REACH`."""
        d = self.data
        x, y, z = d.xpos[self._trunk]
        yaw = d.qpos[self._qpos["yaw"]]
        c, s = math.cos(yaw), math.sin(yaw)
        top = z + self.shape.trunk_half[2] + 0.002  # inside the head, never above it
        lowest = math.inf
        point, up, geom = self._up_point, self._up_axis, self._up_geom
        for px, py in self._up_grid:
            point[0], point[1], point[2] = x + c * px - s * py, y + s * px + c * py, top
            dist = mujoco.mj_ray(self.model, d, point, up, self._ray_group, 1, self._trunk, geom)
            if 0 <= dist < lowest:
                lowest = dist
        if lowest > UP_REACH:
            return desired
        ceiling = top + lowest - 0.005
        return min(desired, max(ceiling - self.shape.top, float(z)))

    def _support(self, first: bool = False) -> float:
        """Highest surface under the legs' footprint that the current step can stand on.

        Each ray aims at its grid point at the current support height and goes on down; where
        only the floor is in reach of every ray the answer is the floor, uncast.
        """
        d = self.data
        x, y, z = d.xpos[self._trunk].tolist()
        origin_z = z - self.shape.trunk_half[2] - 0.002
        drop = min(self.support - origin_z, -0.05)
        reach = self._support_reach * max(origin_z, 0.0) / -drop  # where the widest ray meets z = 0
        if self._clearance.clear(x, y, reach):
            return 0.0
        yaw = float(d.qpos[self._qpos["yaw"]])
        inputs = (self.support, self.posture.step, first)
        cached = self._support_cache.get(x, y, z, yaw, inputs)
        if cached is None:
            cached = self._cast_support(x, y, origin_z, drop, yaw, first)
            self._support_cache.put(x, y, z, yaw, inputs, cached)
        return cached

    def _cast_support(
        self, x: float, y: float, origin_z: float, drop: float, yaw: float, first: bool
    ) -> float:
        if drop != self._ray_drop:
            body = self._ray_body
            body[:, :2] = self._ray_grid
            body[:, 2] = drop
            body /= np.sqrt((body * body).sum(axis=1))[:, None]
            self._ray_drop, self._ray_down = drop, body[:, 2].tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        origin = self._ray_origin
        origin[0], origin[1], origin[2] = x, y, origin_z
        vec, rot = self._ray_vec, self._ray_rot
        rot[0, 0], rot[0, 1], rot[1, 0], rot[1, 1] = c, s, -s, c
        np.dot(self._ray_body, rot, out=vec)  # rows turned by the body's yaw
        mujoco.mj_multiRay(
            self.model,
            self.data,
            origin,
            vec.reshape(-1),
            self._ray_group,
            1,
            self._trunk,
            self._ray_geom,
            self._ray_dist,
            None,
            len(vec),
            5.0,
        )
        highest, hit = -math.inf, False
        limit = math.inf if first else self.support + self.posture.step + STEP_MARGIN
        for dist, down in zip(self._ray_dist.tolist(), self._ray_down, strict=True):
            if dist >= 0:
                hit = True
                height = origin_z + dist * down
                if highest < height <= limit:
                    highest = height
        if not hit:
            return 0.0
        return highest if highest > -math.inf else self.support

    def _set_ctrl(self) -> None:
        yaw = float(self.data.qpos[self._qpos["yaw"]])
        c, s = math.cos(yaw), math.sin(yaw)
        cmd = self.command
        self.data.ctrl[self._ctrl_order] = (
            c * cmd.vx - s * cmd.vy,
            s * cmd.vx + c * cmd.vy,
            cmd.yaw,
            self.target_z,
            self._legs_target(),
        )

    def hold(self) -> None:
        """Stop at once: zero command and zero velocity (the Go1 stands still when told)."""
        self.command = Velocity()
        self.data.qvel[:] = 0.0
        self._set_ctrl()

    def _robot_contacts(self, into: set[str]) -> None:
        robot, obstacle = self._robot_geoms, self._obstacle_of_geom
        for g1, g2 in self.data.contact.geom.tolist():
            if g1 in robot:
                name = obstacle.get(g2)
            elif g2 in robot:
                name = obstacle.get(g1)
            else:
                continue
            if name is not None:
                into.add(name)

    def run(
        self, seconds: float, stop: threading.Event | None = None, stop_at_goal: bool = True
    ) -> RunReport:
        """Hold the current command for `seconds` of sim time (whole control ticks)."""
        ticks = max(0, round(seconds / CONTROL_DT))
        report = RunReport(0.0, False, False)
        model, data, step, substeps = self.model, self.data, mujoco.mj_step, self._substeps
        radius = self.course.success_radius
        for _ in range(ticks):
            if stop is not None and stop.is_set():
                report.stopped = True
                break
            self.support = self._support()
            self.target_z = self._trunk_target()
            self._set_ctrl()
            for _ in range(substeps):
                step(model, data)
            self.time += CONTROL_DT
            report.seconds += CONTROL_DT
            if not self.command.zero:
                self.phase = (self.phase + CONTROL_DT / GAIT_PERIOD) % 1.0
            if data.ncon:
                self._robot_contacts(report.contacts)
            if stop_at_goal and self.goal_distance() <= radius:
                report.goal_reached = True
                break
        report.seconds = round(report.seconds, 6)
        if not report.goal_reached:
            report.goal_reached = self.goal_distance() <= self.course.success_radius
        return report
