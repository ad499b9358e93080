"""The simulated Go1: a rigid "commanded base" robot added to an `MjSpec` from data.

Why a commanded base and not a legged model: the paper runs the Go1's built-in controller, so
what matters for the planner is where the body goes and what stops it, not how the feet move.
The trunk slides in x, y, z and yaws; velocity servos on x, y and yaw take the skill command, so
contact with an obstacle stops the robot (force-limited servos cannot push through a couch). A
z servo holds the trunk at support height + gait height. A child "leg block" with the legs'
footprint rides on its own z slide at support height + step height: things taller than the step
block it, lower ones pass under it and the support rays lift the trunk onto them (climbing).
Drawn legs are visual only; they are posed from the gait phase before each chase render.

Geom groups (also used by the cameras and the support rays):
0 floor and solid obstacles, 1 decoration (visible, no collision), 2 hidden collision hulls,
3 robot collision (hidden), 4 robot visuals (hidden from the head camera), 5 room walls (solid,
hidden from the chase camera so it can look over them like a doll's house).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from vlmpc_types import Gait, SkillCommand

GROUP_SOLID, GROUP_DECOR, GROUP_HULL, GROUP_ROBOT, GROUP_ROBOT_VISUAL, GROUP_WALL = 0, 1, 2, 3, 4, 5

TRUNK_HALF = (0.19, 0.095, 0.055)  # Go1 trunk 0.38 x 0.19 x 0.11 m
HEAD_POS, HEAD_HALF = (0.235, 0.0, 0.03), (0.05, 0.06, 0.045)
LEGS_HALF = (0.24, 0.14, 0.08)  # legs' footprint 0.48 x 0.28 m, 0.16 m of leg height blocked
HEAD_POINT = (0.28, 0.0)  # where "the robot's head" is for the success radius, trunk frame
CAMERA_POS = (0.265, 0.0, 0.045)  # inside the head hull, 2 cm behind its front face
CAMERA_PITCH = math.radians(10.0)  # downward tilt of the D435 on the head mount

LEG_HIPS = ((0.1881, -0.04675), (0.1881, 0.04675), (-0.1881, -0.04675), (-0.1881, 0.04675))
LEG_NAMES = ("FR", "FL", "RR", "RL")
THIGH, CALF = 0.213, 0.213  # Go1 link lengths

TRUNK_MASS, LEGS_MASS = 10.0, 2.0
DEFAULT_HEIGHT = 0.27  # trunk centre above the support surface when walking
MIN_HEIGHT, MAX_HEIGHT = 0.15, 0.30  # the Go1 controller's reachable body heights
STEP_WALK, STEP_CLIMB, STEP_CRAWL = 0.05, 0.13, 0.04
CRAWL_BELOW = DEFAULT_HEIGHT - 0.06  # a commanded height below this walks with a crawl step

# Servo limits: strong enough to move the robot briskly, weak enough that furniture stops it.
XY_FORCE, YAW_TORQUE, Z_FORCE, LEGS_FORCE = 60.0, 8.0, 1000.0, 1000.0
XY_GAIN, YAW_GAIN = 400.0, 8.0
Z_KP, LEGS_KP = 20000.0, 20000.0


@dataclass(frozen=True, slots=True)
class Shape:
    """A robot's size in the sim, in its trunk frame (metres): what collides, where the head,
    its success point and the camera are, and the probe grids that cover it: support rays
    under the legs' footprint, upward rays over the trunk and head."""

    trunk_half: tuple[float, float, float]
    head_pos: tuple[float, float, float]
    head_half: tuple[float, float, float]
    legs_half: tuple[float, float, float]
    head_point: tuple[float, float]
    camera_pos: tuple[float, float, float]
    #: the drawn legs: hip joints, and how far out from its hip each thigh hangs
    hips: tuple[tuple[float, float], ...]
    thigh_out: float
    support_xs: tuple[float, ...]
    support_ys: tuple[float, ...]
    up_xs: tuple[float, ...]
    up_ys: tuple[float, ...]

    @property
    def top(self) -> float:
        """The highest point above the trunk centre (the head's top, or the trunk's)."""
        return max(self.head_pos[2] + self.head_half[2], self.trunk_half[2])

    @property
    def support_reach(self) -> float:
        """How far from the trunk centre the widest support ray starts."""
        return math.hypot(max(map(abs, self.support_xs)), max(map(abs, self.support_ys)))

    @property
    def up_radius(self) -> float:
        """How far from the trunk centre the widest upward probe is."""
        return math.hypot(max(map(abs, self.up_xs)), max(map(abs, self.up_ys)))


def _up_xs(front: float) -> tuple[float, ...]:
    """Upward probes 4 cm apart from the trunk's back to the head's front: a sparse grid
    slipped between a bench's seat slats (2 cm apart) and let the trunk stand up into them."""
    return tuple(round(-0.19 + 0.04 * i, 3) for i in range(round((front + 0.19) / 0.04) + 1))


GO1_SHAPE = Shape(
    trunk_half=TRUNK_HALF,
    head_pos=HEAD_POS,
    head_half=HEAD_HALF,
    legs_half=LEGS_HALF,
    head_point=HEAD_POINT,
    camera_pos=CAMERA_POS,
    hips=LEG_HIPS,
    thigh_out=0.07,
    support_xs=(-0.22, -0.11, 0.0, 0.11, 0.22),
    support_ys=(-0.12, 0.0, 0.12),
    up_xs=_up_xs(HEAD_POS[0] + HEAD_HALF[0]),  # -0.19 ... 0.29
    up_ys=(-0.09, 0.0, 0.09),
)

#: The Go2 from Unitree's description (go2_description): the same trunk box as the Go1's
#: (0.376 x 0.094 x 0.114 m collision, the sim's trunk widened over the hip motors for both),
#: hips at (+-0.1934, +-0.0465) with thighs 0.0955 m out (the Go1's: 0.1881, 0.04675, 0.08),
#: so its legs' footprint is about 2 cm wider a side and 1 cm longer; its head reaches 5 cm
#: farther forward (a 0.1 m round head at x 0.285 m, its camera in the nose) and is lower
#: (top 5.5 cm above the trunk centre, level with the trunk's top).
GO2_HEAD_POS, GO2_HEAD_HALF = (0.285, 0.0, 0.01), (0.05, 0.05, 0.045)
GO2_SHAPE = Shape(
    trunk_half=TRUNK_HALF,
    head_pos=GO2_HEAD_POS,
    head_half=GO2_HEAD_HALF,
    legs_half=(0.25, 0.155, 0.08),
    head_point=(0.33, 0.0),
    camera_pos=(0.315, 0.0, 0.02),
    hips=((0.1934, -0.0465), (0.1934, 0.0465), (-0.1934, -0.0465), (-0.1934, 0.0465)),
    thigh_out=0.0955,
    support_xs=(-0.23, -0.115, 0.0, 0.115, 0.23),
    support_ys=(-0.135, 0.0, 0.135),
    up_xs=_up_xs(GO2_HEAD_POS[0] + GO2_HEAD_HALF[0]),  # -0.19 ... 0.33
    up_ys=(-0.09, 0.0, 0.09),
)


@dataclass(frozen=True, slots=True)
class Body:
    """What the sim's robot does differently for each robot it stands in for: its size and
    how high its ordinary gait steps. Postures (heights, crawl and climb steps) and the camera's
    field of view and tilt are the Go1's for all."""

    name: str
    #: the highest edge its ordinary walking gait steps onto
    walk_step: float
    shape: Shape = GO1_SHAPE


GO1 = Body("go1", STEP_WALK)
#: The Go2's ordinary gait steps onto curbs and stairs (Unitree gives about 15-16 cm for the
#: Go2); the sim keeps it at its own climb step, 13 cm, below that figure.
GO2 = Body("go2", STEP_CLIMB, GO2_SHAPE)


@dataclass(frozen=True, slots=True)
class Posture:
    """What a skill command means for the body: trunk height and step height over support."""

    height: float
    step: float
    name: str

    @classmethod
    def from_command(cls, command: SkillCommand, body: Body = GO1) -> tuple[Posture, bool]:
        """Map the Go1's (gait, body-height delta) to a posture; True when height was clamped.
        A walk steps as high as `body`'s gait does."""
        wanted = DEFAULT_HEIGHT + command.body_height
        height = min(max(wanted, MIN_HEIGHT), MAX_HEIGHT)
        if command.gait == Gait.CLIMB_STAIR:
            posture = cls(height, STEP_CLIMB, "climb")
        elif height < CRAWL_BELOW:
            posture = cls(height, STEP_CRAWL, "crawl")
        else:
            posture = cls(height, body.walk_step, "walk")
        return posture, abs(height - wanted) > 1e-9


WALK = Posture(DEFAULT_HEIGHT, STEP_WALK, "walk")
CRAWL = Posture(MIN_HEIGHT, STEP_CRAWL, "crawl")
POSTURES = {"walk": WALK, "crawl": CRAWL, "climb": Posture(DEFAULT_HEIGHT, STEP_CLIMB, "climb")}


def _box(
    body: mujoco.MjsBody,
    name: str,
    pos: tuple[float, ...],
    half: tuple[float, ...],
    rgba: tuple[float, ...],
    group: int,
    collide: bool,
) -> mujoco.MjsGeom:
    geom = body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(pos), size=list(half))
    geom.rgba = list(rgba)
    geom.group = group
    geom.contype = geom.conaffinity = 1 if collide else 0
    if not collide:
        geom.mass = 0.0
        geom.density = 0.0
    return geom


def add_robot(
    spec: mujoco.MjSpec,
    shape: Shape = GO1_SHAPE,
    colour: tuple[float, float, float] = (0.2, 0.2, 0.22),
) -> None:
    """Add the trunk (with head, camera, chase camera, drawn legs) and the leg block."""
    trunk = spec.worldbody.add_body(name="trunk", pos=[0.0, 0.0, 0.0])
    trunk.gravcomp = 1.0
    for name, axis, kind in (
        ("x", (1, 0, 0), mujoco.mjtJoint.mjJNT_SLIDE),
        ("y", (0, 1, 0), mujoco.mjtJoint.mjJNT_SLIDE),
        ("z", (0, 0, 1), mujoco.mjtJoint.mjJNT_SLIDE),
        ("yaw", (0, 0, 1), mujoco.mjtJoint.mjJNT_HINGE),
    ):
        trunk.add_joint(name=f"base_{name}", type=kind, axis=list(axis))
    body_rgba = (*colour, 1.0)
    trunk_half, head_pos, head_half = shape.trunk_half, shape.head_pos, shape.head_half
    trunk_geom = _box(trunk, "trunk", (0, 0, 0), trunk_half, body_rgba, GROUP_ROBOT, True)
    trunk_geom.mass = TRUNK_MASS
    _box(trunk, "head", head_pos, head_half, body_rgba, GROUP_ROBOT, True).mass = 0.5
    _box(trunk, "trunk_shell", (0, 0, 0), trunk_half, body_rgba, GROUP_ROBOT_VISUAL, False)
    _box(trunk, "head_shell", head_pos, head_half, (0.15, 0.15, 0.16, 1), GROUP_ROBOT_VISUAL, False)
    camera_x, _, camera_z = shape.camera_pos
    _box(
        trunk,
        "camera_shell",
        (round(camera_x + 0.022, 3), 0, camera_z),  # its glass 2 cm ahead of the lens
        (0.006, 0.045, 0.013),
        (0.05, 0.05, 0.05, 1),
        GROUP_ROBOT_VISUAL,
        False,
    )
    for i, (hx, hy) in enumerate(shape.hips):
        side = 1.0 if hy > 0 else -1.0
        for part, radius in (("thigh", 0.022), ("calf", 0.016)):
            geom = trunk.add_geom(
                name=f"{LEG_NAMES[i]}_{part}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                pos=[hx, hy + side * shape.thigh_out, -0.1],
                size=[radius, 0.1, 0],
            )
            geom.rgba = [0.12, 0.12, 0.13, 1] if part == "calf" else [*colour, 1]
            geom.group = GROUP_ROBOT_VISUAL
            geom.contype = geom.conaffinity = 0
            geom.mass = geom.density = 0.0
    head = trunk.add_camera(name="head", pos=list(shape.camera_pos))
    # MuJoCo cameras look down their -z axis with +y up: rotate so -z points forward (+x),
    # then tilt down by the mount pitch.
    head.quat = list(_camera_quat(CAMERA_PITCH))
    chase = trunk.add_camera(name="chase", pos=[-1.3, 0.0, 1.0])
    chase.quat = list(_camera_quat(math.radians(32.0)))
    chase.fovy = 60.0

    legs = trunk.add_body(name="legs", pos=[0.0, 0.0, 0.0])
    legs.gravcomp = 1.0
    legs.add_joint(name="legs_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    legs_geom = _box(
        legs, "legs", (0, 0, 0), shape.legs_half, (0.3, 0.3, 0.3, 0.3), GROUP_ROBOT, True
    )
    legs_geom.mass = LEGS_MASS

    for name, joint, gain, limit in (
        ("vx", "base_x", XY_GAIN, XY_FORCE),
        ("vy", "base_y", XY_GAIN, XY_FORCE),
        ("vyaw", "base_yaw", YAW_GAIN, YAW_TORQUE),
    ):
        act = spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_velocity(kv=gain)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-limit, limit]
    total = TRUNK_MASS + 0.5 + LEGS_MASS
    for name, joint, kp, limit, mass in (
        ("z", "base_z", Z_KP, Z_FORCE, total),
        ("legs_z", "legs_z", LEGS_KP, LEGS_FORCE, LEGS_MASS),
    ):
        act = spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, kv=2.0 * math.sqrt(kp * mass))
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-limit, limit]


def _camera_quat(pitch_down: float) -> np.ndarray:
    """Quaternion turning a MuJoCo camera (looks along -z) to look along +x, pitched down."""
    # columns: the camera's x (image right) = world -y, y (image up) = world z, z = world -x
    forward = np.zeros(4)
    mujoco.mju_mat2Quat(forward, np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]], float).ravel())
    tilt = np.zeros(4)
    mujoco.mju_axisAngle2Quat(tilt, np.array([1.0, 0.0, 0.0]), -pitch_down)
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, forward, tilt)
    return out


def leg_angles(hip_height: float, phase: float, speed: float, index: int) -> tuple[float, float]:
    """Thigh and knee angles (rad) of a drawn leg: a trot by phase, feet on the ground.

    Diagonal pairs (FR+RL, FL+RR) swing half a period apart; the swing lifts the foot and moves
    it forward by a stride proportional to speed. Pure kinematics, for pictures only.
    """
    offset = 0.0 if index in (0, 3) else 0.5
    p = (phase + offset) % 1.0
    stride = min(abs(speed), 0.8) * 0.18
    if p < 0.5:  # stance: foot slides back under the hip
        foot_x, lift = stride * (0.5 - 2 * p), 0.0
    else:  # swing
        s = (p - 0.5) * 2
        foot_x, lift = stride * (s - 0.5), 0.06 * math.sin(math.pi * s) * (stride > 0)
    reach = min(max(math.hypot(foot_x, hip_height - lift), 0.08), THIGH + CALF - 1e-3)
    knee = math.acos((THIGH**2 + CALF**2 - reach**2) / (2 * THIGH * CALF))
    thigh = math.atan2(foot_x, hip_height - lift) - (math.pi - knee) / 2  # knee behind hip
    return thigh, knee
