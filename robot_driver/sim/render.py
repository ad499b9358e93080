"""Pictures of a trial: head camera RGB + depth (what the planner sees), chase and map views.

One `SimRenderer` per episode: creating a MuJoCo renderer costs 150-430 ms on these machines,
so each image size gets one renderer, made on first use and closed with the episode. The
renderer compiles the world's full spec (with decoration) into its own model and poses it from
the physics state before each picture; the physics model has no decoration to pose.

Shadows are off by default (they cost 4-8x per frame on a CPU). The head camera renders
without multisampling: a camera sensor has none either, and 4x MSAA in software GL (llvmpipe)
costs 2.5x the CPU of a head frame; the views for people (chase, overhead) keep it. The head
camera also tessellates round shapes more coarsely (`HEAD_QUALITY`): its blobs and stems are a
few pixels to a few dozen across, and triangles are most of a frame's cost in llvmpipe. The
head camera hides the robot's own geoms (it sits inside the head hull); the chase and overhead
views show the drawn robot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

import cv2
import mujoco
import numpy as np
import numpy.typing as npt

from robot_driver.sim import robot_model as rm
from robot_driver.sim.physics import SimWorld
from robot_driver.sim.world import D435_HFOV_DEG, D435_VFOV_DEG
from vlmpc_types import CameraIntrinsics, Pose

MAX_DEPTH = 10.0  # metres; like a D435, farther (sky) reads 0 = no return
HEAD_SAMPLES = 0  # multisamples of the head camera's offscreen buffer (see the docstring)
VIEW_SAMPLES = 4  # and of the chase and overhead views
HEAD_QUALITY = (12, 7)  # slices and stacks of the head camera's spheres, ellipsoids, cylinders
View = Literal["head", "chase", "overhead"]
RGB = npt.NDArray[np.uint8]
Depth = npt.NDArray[np.float32]


def head_intrinsics(
    width: int, height: int, camera_height: float | None = None
) -> CameraIntrinsics:
    """Pinhole intrinsics of the head image at a size (D435 colour FOV, centred)."""
    fx = (width / 2) / math.tan(math.radians(D435_HFOV_DEG) / 2)
    fy = (height / 2) / math.tan(math.radians(D435_VFOV_DEG) / 2)
    return CameraIntrinsics(
        width=width,
        height_px=height,
        fx=fx,
        fy=fy,
        cx=width / 2,
        cy=height / 2,
        height=camera_height,
        pitch=rm.CAMERA_PITCH,
    )


class SimRenderer:
    """Renders one `SimWorld`. Not thread-safe: the caller serialises with the physics."""

    def __init__(
        self,
        world: SimWorld,
        head_size: tuple[int, int] = (320, 240),
        view_size: tuple[int, int] = (480, 360),
        shadows: bool = False,
    ) -> None:
        self.world = world
        self.model = world.spec.compile()
        self.data = mujoco.MjData(self.model)
        self._head_camera = self.model.camera("head").id
        self._legs = [
            (self.model.geom(f"{name}_thigh").id, self.model.geom(f"{name}_calf").id)
            for name in rm.LEG_NAMES
        ]
        self.head_size = head_size
        self.view_size = view_size
        self.shadows = shadows
        self._renderers: dict[tuple[int, int, bool], mujoco.Renderer] = {}
        self._options: dict[str, mujoco.MjvOption] = {}
        for view, groups in (("head", (0, 1, 5)), ("chase", (0, 1, 4)), ("overhead", (0, 1, 4, 5))):
            opt = mujoco.MjvOption()
            opt.geomgroup[:] = [1 if g in groups else 0 for g in range(6)]
            self._options[view] = opt
        self._head_opt = self._options["head"]
        xmin, xmax, ymin, ymax = world.course.bounds
        width = min(view_size[0], 1280)
        self.map_size = (width, min(round(width * (ymax - ymin) / (xmax - xmin)), 960))

    def _renderer(self, size: tuple[int, int], head: bool) -> mujoco.Renderer:
        renderer = self._renderers.get((*size, head))
        if renderer is None:
            # The offscreen buffer and the shape meshes take the model's sample count and
            # tessellation when the context is made.
            quality = self.model.vis.quality
            kept = quality.offsamples, quality.numslices, quality.numstacks
            if head:
                quality.offsamples = HEAD_SAMPLES
                quality.numslices, quality.numstacks = HEAD_QUALITY
            else:
                quality.offsamples = VIEW_SAMPLES
            try:
                renderer = mujoco.Renderer(self.model, height=size[1], width=size[0])
            finally:
                quality.offsamples, quality.numslices, quality.numstacks = kept
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            self._renderers[(*size, head)] = renderer
        return renderer

    def _pose(self) -> None:
        """Put the full model where the physics is (bodies and geoms, then cameras and lights)."""
        self.data.qpos[:] = self.world.data.qpos
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def head(self, depth: bool = True) -> tuple[RGB, Depth | None, CameraIntrinsics]:
        """Head camera RGB (HxWx3 uint8) and depth (HxW float32 metres, 0 = no return)."""
        renderer = self._renderer(self.head_size, True)
        self._pose()
        renderer.update_scene(self.data, camera="head", scene_option=self._head_opt)
        rgb = renderer.render().copy()
        depth_m = _read_depth(renderer, self.model) if depth else None
        cam_z = float(self.data.cam_xpos[self._head_camera][2])
        intrinsics = head_intrinsics(*self.head_size, camera_height=cam_z - self.world.support)
        return rgb, depth_m, intrinsics

    def view(self, which: View) -> RGB:
        """A picture for people: `chase` (behind the robot), `overhead` (map), or `head`."""
        if which == "head":
            return self.head(depth=False)[0]
        self._pose_legs()
        self._pose()
        size = self.map_size if which == "overhead" else self.view_size
        renderer = self._renderer(size, False)
        renderer.update_scene(self.data, camera=which, scene_option=self._options[which])
        return renderer.render().copy()

    def _pose_legs(self) -> None:
        """Pose the drawn legs from the gait phase (visual only)."""
        world, m = self.world, self.model
        hip_height = max(world.pose().z - world.support, 0.1)
        command = world.command
        speed = math.hypot(command.vx, command.vy) + abs(command.yaw) * 0.3
        shape = world.shape
        for i, (hx, hy) in enumerate(shape.hips):
            thigh, knee = rm.leg_angles(hip_height, world.phase, speed, i)
            side = 1.0 if hy > 0 else -1.0
            hip = np.array([hx, hy + side * shape.thigh_out, 0.0])
            knee_pt = hip + rm.THIGH * np.array([math.sin(thigh), 0.0, -math.cos(thigh)])
            calf_dir = thigh + (math.pi - knee)
            foot = knee_pt + rm.CALF * np.array([math.sin(calf_dir), 0.0, -math.cos(calf_dir)])
            for gid, a, b in zip(self._legs[i], (hip, knee_pt), (knee_pt, foot), strict=True):
                axis = b - a
                length = float(np.linalg.norm(axis))
                m.geom_pos[gid] = (a + b) / 2
                m.geom_size[gid][1] = length / 2
                quat = np.zeros(4)
                mujoco.mju_quatZ2Vec(quat, axis / max(length, 1e-9))
                m.geom_quat[gid] = quat

    def map_image(self, pose: Pose | None = None, labels: bool = True) -> RGB:
        """The overhead view with start (blue arrow), goal radius (ring) and obstacle names."""
        image = np.ascontiguousarray(self.view("overhead"))
        course = self.world.course
        to_px = self.world_to_map
        start = course.start
        _arrow(image, to_px, start, (40, 90, 230))
        gx, gy = to_px(course.goal.x, course.goal.y)
        radius = max(
            2,
            round(course.success_radius * self.map_size[1] / (course.bounds[3] - course.bounds[2])),
        )
        cv2.circle(image, (gx, gy), radius, (255, 230, 0), 2, cv2.LINE_AA)
        if pose is not None:
            _arrow(image, to_px, pose, (250, 250, 250))
        if labels:
            seen: set[str] = set()
            for ob in course.obstacles:
                if ob.kind == "wall" or ob.name in seen:
                    continue
                seen.add(ob.name)
                x, y = to_px(ob.x, ob.y)
                cv2.putText(
                    image,
                    ob.name,
                    (x - 4 * len(ob.name), y + 4),
                    cv2.FONT_HERSHEY_SIMPLEX,
                    0.38,
                    (255, 255, 255),
                    1,
                    cv2.LINE_AA,
                )
        return image

    def world_to_map(self, x: float, y: float) -> tuple[int, int]:
        """Pixel of a world point in the overhead image (image right = +x, up = +y)."""
        xmin, xmax, ymin, ymax = self.world.course.bounds
        scale = self.map_size[1] / (ymax - ymin)
        w, h = self.map_size
        return (
            round(w / 2 + (x - (xmin + xmax) / 2) * scale),
            round(h / 2 - (y - (ymin + ymax) / 2) * scale),
        )

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()


def _arrow(
    image: RGB,
    to_px: Callable[[float, float], tuple[int, int]],
    pose: Pose,
    colour: tuple[int, int, int],
) -> None:
    a = to_px(pose.x, pose.y)
    b = to_px(pose.x + 0.45 * math.cos(pose.yaw), pose.y + 0.45 * math.sin(pose.yaw))
    cv2.arrowedLine(image, a, b, colour, 2, cv2.LINE_AA, tipLength=0.35)


def _read_depth(renderer: mujoco.Renderer, model: mujoco.MjModel) -> Depth:
    """Depth in metres from the frame just rendered (0 = no return beyond MAX_DEPTH).

    Reading the depth buffer of the colour render halves the cost of a head observation
    compared with `enable_depth_rendering()` (a second full render). The conversion undoes
    MuJoCo's reverse-Z perspective projection, exactly as `mujoco.Renderer` does.
    """
    rect, context = renderer._rect, renderer._mjr_context
    raw = np.empty((rect.height, rect.width), dtype=np.float32)
    mujoco.mjr_readPixels(None, raw, rect, context)
    extent = model.stat.extent
    near = np.float32(model.vis.map.znear * extent)
    far = np.float32(model.vis.map.zfar * extent)
    c_coef = np.float32(-0.5) * (-(far + near) / (far - near)) - np.float32(0.5)
    d_coef = np.float32(-0.5) * (-(np.float32(2) * far * near) / (far - near))
    metres = d_coef / (np.flipud(raw).astype(np.float64) + c_coef)
    return np.where(metres > MAX_DEPTH, 0.0, metres).astype(np.float32)
