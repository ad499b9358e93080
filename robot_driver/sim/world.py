"""Assemble one trial's MuJoCo model from its parts: arena (floor, sky, light), course, robot.

Everything goes through `mujoco.MjSpec` (no XML templates), in the spirit of dm_control's
composer: the course data and the robot model are separate pieces composed here. The full
spec is what the cameras see; `physics_spec` strips it to what the physics needs (the
decoration is most of the geoms, and every `mj_step` poses every geom).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from robot_driver.sim.course import Course
from robot_driver.sim.light import add_sun
from robot_driver.sim.obstacles import add_obstacle, toy
from robot_driver.sim.robot_model import (
    GO1_SHAPE,
    GROUP_DECOR,
    GROUP_ROBOT_VISUAL,
    Shape,
    add_robot,
)

TIMESTEP = 0.005
D435_HFOV_DEG, D435_VFOV_DEG = 69.4, 42.5  # RealSense D435 colour sensor field of view
MAX_OFFSCREEN = (1280, 960)
# Rendering only: MuJoCo draws a plane as a grid of quads this far apart (capped at 200 x 200).
# The floor is lit evenly (directional lights), so a 1 m grid draws the same pixels as a 0.1 m
# one at a tenth of the vertices; the fine grid alone cost 5-7 ms of a 320x240 head frame.
FLOOR_GRID = 1.0
VISUAL_GROUPS = (GROUP_DECOR, GROUP_ROBOT_VISUAL)


@dataclass(frozen=True, slots=True)
class Theme:
    """Floor and sky that read as indoor (wood floor, pale walls) or outdoor (grass, sky)."""

    floor: tuple[tuple[float, float, float], tuple[float, float, float]]
    floor_builtin: int
    floor_repeat: float
    sky: tuple[tuple[float, float, float], tuple[float, float, float]]


THEMES = {
    "indoor": Theme(
        ((0.63, 0.53, 0.41), (0.58, 0.48, 0.37)),
        mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        0.35,
        ((0.86, 0.85, 0.82), (0.72, 0.71, 0.68)),
    ),
    "outdoor": Theme(
        ((0.3, 0.44, 0.22), (0.24, 0.38, 0.18)),
        mujoco.mjtBuiltin.mjBUILTIN_FLAT,
        1.5,
        ((0.55, 0.7, 0.9), (0.88, 0.92, 0.96)),
    ),
}


def _arena(spec: mujoco.MjSpec, course: Course) -> None:
    theme = THEMES[course.setting]
    sky = spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        width=256,
        height=256,
    )
    sky.rgb1, sky.rgb2 = list(theme.sky[0]), list(theme.sky[1])
    floor_tex = spec.add_texture(
        name="floor",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=theme.floor_builtin,
        width=256,
        height=256,
    )
    floor_tex.rgb1, floor_tex.rgb2 = list(theme.floor[0]), list(theme.floor[1])
    if course.setting == "outdoor":
        floor_tex.mark = mujoco.mjtMark.mjMARK_RANDOM
        floor_tex.random = 0.25
        floor_tex.markrgb = list(theme.floor[1])
    material = spec.add_material(
        name="floor", texuniform=True, texrepeat=[1 / theme.floor_repeat, 1 / theme.floor_repeat]
    )
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor"
    xmin, xmax, ymin, ymax = course.bounds
    floor = spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        pos=[(xmin + xmax) / 2, (ymin + ymax) / 2, 0],
        size=[(xmax - xmin) / 2 + 20, (ymax - ymin) / 2 + 20, FLOOR_GRID],
    )
    floor.material = "floor"
    floor.group = 0
    add_sun(spec, course.light)


def _overhead_camera(spec: mujoco.MjSpec, course: Course) -> None:
    """An orthographic map camera looking straight down: image right = +x, image up = +y."""
    xmin, xmax, ymin, ymax = course.bounds
    cam = spec.worldbody.add_camera(name="overhead", pos=[(xmin + xmax) / 2, (ymin + ymax) / 2, 12])
    cam.proj = mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
    cam.fovy = ymax - ymin


def _head_intrinsics(spec: mujoco.MjSpec) -> None:
    """Give the head camera the D435 colour field of view (69.4° x 42.5°, non-square pixels at
    4:3 image sizes) through MuJoCo's sensor-size intrinsics."""
    cam = spec.camera("head")
    cam.resolution = [320, 240]
    cam.focal_length = [1.0, 1.0]
    cam.sensor_size = [
        2 * math.tan(math.radians(D435_HFOV_DEG) / 2),
        2 * math.tan(math.radians(D435_VFOV_DEG) / 2),
    ]


def build_spec(course: Course, rng: np.random.Generator, shape: Shape = GO1_SHAPE) -> mujoco.MjSpec:
    """The full model spec for one placed course with a robot of `shape` in it; `rng` draws
    decoration (leaf blobs, stems)."""
    spec = mujoco.MjSpec()
    spec.modelname = f"vlmpc-{course.name}"
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.global_.offwidth, spec.visual.global_.offheight = MAX_OFFSCREEN
    spec.visual.quality.shadowsize = 1024
    spec.visual.quality.numslices, spec.visual.quality.numstacks = 14, 8  # CPU rendering
    spec.visual.map.zfar = 30.0
    spec.stat.extent = 10.0
    spec.visual.map.znear = 0.0005  # 5 mm: the head camera sits 2 cm inside the collision hull
    _arena(spec, course)
    for obstacle in course.obstacles:
        add_obstacle(spec, obstacle, rng)
    goal = spec.worldbody.add_body(name="goal", pos=[course.goal.x, course.goal.y, 0])
    goal.quat = [math.cos(course.goal.yaw / 2), 0, 0, math.sin(course.goal.yaw / 2)]
    toy(goal)
    add_robot(spec, shape)
    _head_intrinsics(spec)
    _overhead_camera(spec, course)
    return spec


def physics_spec(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """A copy of `spec` without its visual-only geoms (decoration, drawn robot parts).

    They never collide, weigh nothing and sit outside the support rays' groups, so the physics
    is the same without them; bodies, joints and cameras stay, so `qpos` means the same in
    both models (the renderer poses its full model from the physics state).
    """
    stripped = spec.copy()
    for geom in list(stripped.geoms):
        if geom.group in VISUAL_GROUPS:
            if geom.contype or geom.conaffinity:
                raise ValueError(f"visual-only geom {geom.name!r} collides")
            stripped.delete(geom)
    return stripped
