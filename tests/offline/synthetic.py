"""Synthetic head-camera frames: boxes on a floor, ray-cast into depth + colour with numpy.

Coordinates are the robot's (x forward, y left, z up from the floor); the camera sits at the
origin at `height` and looks forward, pitched down by `pitch`. Depth is planar (along the
optical axis), as MuJoCo and a RealSense give it. Enough to put a wall, a step, a bench or the
red toy in front of the planner without a simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from vlmpc_types import CameraIntrinsics, Observation, Pose

FLOOR_RGB = (110, 120, 100)
SKY_DEPTH = 0.0  # no return


@dataclass(frozen=True, slots=True)
class Box:
    """Axis-aligned box in the robot frame: x0..x1 forward, y0..y1 left, z0..z1 up."""

    x0: float
    x1: float
    y0: float
    y1: float
    z0: float
    z1: float
    rgb: tuple[int, int, int] = (140, 110, 80)


RED = (220, 20, 25)


def intrinsics(
    width: int = 320, height_px: int = 240, fovy_deg: float = 58.0, cam_height: float = 0.315
) -> CameraIntrinsics:
    fy = (height_px / 2) / math.tan(math.radians(fovy_deg) / 2)
    return CameraIntrinsics(
        width=width,
        height_px=height_px,
        fx=fy,
        fy=fy,
        cx=(width - 1) / 2,
        cy=(height_px - 1) / 2,
        height=cam_height,
        pitch=math.radians(10.0),
    )


def render(
    boxes: list[Box], camera: CameraIntrinsics | None = None
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32]]:
    """(rgb, depth) of the boxes on a floor; floor beyond 6 m and sky give no depth."""
    cam = camera or intrinsics()
    assert cam.height is not None
    v, u = np.mgrid[0 : cam.height_px, 0 : cam.width].astype(np.float64)
    # Ray in camera coordinates with unit optical component, so the hit parameter is z-depth.
    xc, yc = (u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy
    cp, sp = math.cos(cam.pitch), math.sin(cam.pitch)
    dx = cp - yc * sp  # forward
    dy = -xc  # left
    dz = -(yc * cp + sp)  # up
    origin = (0.0, 0.0, cam.height)
    best = np.full(u.shape, np.inf)
    rgb = np.zeros((*u.shape, 3), dtype=np.uint8)
    rgb[...] = (150, 190, 230)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(dz < 0, -origin[2] / dz, np.inf)
    t_floor[t_floor * dx > 6.0] = np.inf
    floor = np.isfinite(t_floor)
    best[floor] = t_floor[floor]
    rgb[floor] = FLOOR_RGB
    for box in boxes:
        t_near = np.full(u.shape, -np.inf)
        t_far = np.full(u.shape, np.inf)
        for d, o, lo, hi in (
            (dx, origin[0], box.x0, box.x1),
            (dy, origin[1], box.y0, box.y1),
            (dz, origin[2], box.z0, box.z1),
        ):
            with np.errstate(divide="ignore", invalid="ignore"):
                t1, t2 = (lo - o) / d, (hi - o) / d
            parallel = np.abs(d) < 1e-12
            inside = (o >= lo) & (o <= hi)
            t1 = np.where(parallel, np.where(inside, -np.inf, np.inf), t1)
            t2 = np.where(parallel, np.where(inside, np.inf, -np.inf), t2)
            t_near = np.maximum(t_near, np.minimum(t1, t2))
            t_far = np.minimum(t_far, np.maximum(t1, t2))
        hit = (t_near <= t_far) & (t_near > 0) & (t_near < best)
        best[hit] = t_near[hit]
        rgb[hit] = box.rgb
    depth = np.where(np.isfinite(best), best, SKY_DEPTH).astype(np.float32)
    return rgb, depth


def observation(
    boxes: list[Box],
    pose: Pose | None = None,
    step: int = 0,
    camera: CameraIntrinsics | None = None,
    with_depth: bool = True,
) -> Observation:
    cam = camera or intrinsics()
    rgb, depth = render(boxes, cam)
    return Observation(
        rgb=rgb,
        timestamp=float(step),
        step=step,
        depth=depth if with_depth else None,
        pose=pose,
        intrinsics=cam,
    )


def wall(distance: float, half_width: float = 2.0, height: float = 1.0) -> Box:
    return Box(distance, distance + 0.2, -half_width, half_width, 0.0, height, (180, 170, 160))


def step(distance: float, height: float, half_width: float = 1.5, length: float = 0.6) -> Box:
    return Box(distance, distance + length, -half_width, half_width, 0.0, height, (120, 80, 50))


def overhang(distance: float, underside: float, top: float = 0.42, depth: float = 0.6) -> Box:
    return Box(distance, distance + depth, -1.0, 1.0, underside, top, (90, 60, 40))


def toy(distance: float, lateral: float = 0.0, size: float = 0.12) -> Box:
    half = size / 2
    return Box(distance, distance + size, lateral - half, lateral + half, 0.0, size, RED)
