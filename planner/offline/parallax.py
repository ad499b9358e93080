"""Depth at image edges from two colour frames and the odometry between them (motion stereo).

A camera without depth still moves: between two decisions the robot walked, backed or turned
(the head camera sits ahead of the turning centre, so even a turn moves it sideways). With both
poses known, a point seen in the newer frame lies on a known line in the older one, and where
along that line it matches says how far away it is. The search is a plane sweep over inverse
depth for the newer frame's edge pixels (where a match can be found at all): each candidate
depth is lifted into the world with the newer pose, projected into the older frame, and scored
by the zero-mean absolute difference of a small dilated patch. A pixel keeps its best depth
only when that match is clearly better than any other along the line.

This is what colour alone cannot say: a couch or bench seat's front edge above the floor, a
hedge filling the bottom of the view, a stool's bars, each at its true distance. The points
join the colour depth image (`colour_scene.py`), so the rest of the planner reads them as depth.

Everything is integer or element-wise float64 arithmetic (no BLAS, no vectorised libm): the
same frames give the same depths on any CPU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from planner.offline.settings import OfflineSettings

Camera = tuple[float, float, float, float, float, float]
FloatArray = npt.NDArray[np.float64]

#: the patch: 3 x 3 samples two pixels apart (a 5 x 5 window for the price of 9 reads)
_OFFSETS = [(dv, du) for dv in (-2, 0, 2) for du in (-2, 0, 2)]
_MARGIN = 2
#: nearest depth searched (metres); the farthest is the planner's max_range
_NEAREST = 0.25
#: a pixel's candidates must spread along the older frame's line by at least this many pixels
#: between neighbouring depths near the chosen one, else the depth is not measurable there
_MIN_SPREAD_PX = 0.75
#: candidates this close (in steps) to the best are its own basin, not a rival match
_BASIN = 2


@dataclass(frozen=True, slots=True)
class Frame:
    """A grey image with the camera's model and its pose (x, y, yaw of the body centre)."""

    grey: npt.NDArray[np.uint8]
    camera: Camera
    pose: tuple[float, float, float]


@dataclass(slots=True)
class MotionStereo:
    """The last decision's frame, for the next to be matched against."""

    last: Frame | None = None

    def copy(self) -> MotionStereo:
        return MotionStereo(self.last)  # frames are never changed in place


def grey(rgb: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    return np.asarray(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), dtype=np.uint8)


def _cam_to_robot(camera: Camera) -> tuple[float, float]:
    pitch = camera[5]
    return math.cos(pitch), math.sin(pitch)


def _camera_pose(frame: Frame, forward: float) -> tuple[float, float, float, float, float]:
    """The camera's world x, y, its yaw's cos and sin, and its height."""
    x, y, yaw = frame.pose
    c, s = math.cos(yaw), math.sin(yaw)
    return x + forward * c, y + forward * s, c, s, frame.camera[4]


def _padded(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.int16]:
    return np.pad(image.astype(np.int16), _MARGIN, mode="edge")


def _match_cost(
    older: npt.NDArray[np.uint8],
    at_v: npt.NDArray[np.intp],
    at_u: npt.NDArray[np.intp],
    newer: npt.NDArray[np.uint8],
    v: npt.NDArray[np.intp],
    u: npt.NDArray[np.intp],
) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int32]]:
    """Each newer pixel's patch against the older frame's at each candidate place (n x d), and
    the patch's own contrast (n): sums of absolute differences of each sample from the patch's
    centre, so a brightness change between the frames costs nothing."""
    old, new = _padded(older), _padded(newer)
    old_width, new_width = old.shape[1], new.shape[1]
    old_flat, new_flat = old.ravel(), new.ravel()
    base_old = (at_v + _MARGIN) * old_width + at_u + _MARGIN
    base_new = (v + _MARGIN) * new_width + u + _MARGIN
    centre_old, centre_new = old_flat[base_old], new_flat[base_new]
    cost = np.zeros(base_old.shape, dtype=np.int32)
    contrast = np.zeros(base_new.shape, dtype=np.int32)
    for dv, du in _OFFSETS:
        if dv == 0 and du == 0:
            continue
        a = new_flat[base_new + dv * new_width + du] - centre_new
        b = old_flat[base_old + dv * old_width + du] - centre_old
        cost += np.abs(b - a[:, None])
        contrast += np.abs(a)
    return cost, contrast


def edge_pixels(
    image: npt.NDArray[np.uint8], settings: OfflineSettings
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Rows and columns, on the depth perception's stride grid, where the image has an edge."""
    gx = cv2.Sobel(image, cv2.CV_16S, 1, 0, ksize=3)
    gy = cv2.Sobel(image, cv2.CV_16S, 0, 1, ksize=3)
    strength = np.abs(gx.astype(np.int32)) + np.abs(gy.astype(np.int32))
    step = settings.depth_stride
    grid = strength[::step, ::step]
    rows, cols = np.nonzero(grid >= settings.parallax_edge)
    thin = max(1, -(-rows.size // settings.parallax_points))  # at most parallax_points
    return rows[::thin] * step, cols[::thin] * step


def parallax_depth(
    older: Frame, newer: Frame, settings: OfflineSettings
) -> npt.NDArray[np.float32] | None:
    """Planar depth (metres, 0 = unknown) at the newer frame's edge pixels, or None when the
    camera hardly moved between the frames (nothing can be measured)."""
    forward = settings.camera_forward
    x1, y1, c1, s1, h1 = _camera_pose(older, forward)
    x2, y2, c2, s2, h2 = _camera_pose(newer, forward)
    if math.hypot(x2 - x1, y2 - y1) < settings.parallax_baseline:
        return None
    rows_px, cols_px = newer.grey.shape
    v, u = edge_pixels(newer.grey, settings)
    if u.size == 0:
        return None

    # the newer camera's rays in its robot frame (forward, left, up per metre of planar depth)
    fx2, fy2, cx2, cy2, _, _ = newer.camera
    cp2, sp2 = _cam_to_robot(newer.camera)
    rx = (u.astype(np.float64) - cx2) / fx2
    ry = (v.astype(np.float64) - cy2) / fy2
    ray_forward = cp2 - ry * sp2
    ray_left = -rx
    ray_down = ry * cp2 + sp2

    # candidates even in inverse depth, from the nearest to where the ray meets the floor (a
    # point below the floor is not there) or max_range
    far = np.full(u.shape, settings.max_range)
    meets = ray_down > 1e-3
    far[meets] = np.minimum(far[meets], h2 / ray_down[meets] * 1.3)
    far = np.maximum(far, _NEAREST * 2)
    share = np.linspace(0.0, 1.0, settings.parallax_depths)[None, :]
    inverse = 1.0 / _NEAREST + (1.0 / far - 1.0 / _NEAREST)[:, None] * share
    z = 1.0 / inverse
    fwd = ray_forward[:, None] * z
    left = ray_left[:, None] * z
    up = h2 - ray_down[:, None] * z
    wx = x2 + fwd * c2 - left * s2
    wy = y2 + fwd * s2 + left * c2

    # into the older camera: its robot frame, then its optical frame, then its pixels
    dx, dy = wx - x1, wy - y1
    fwd1 = dx * c1 + dy * s1
    left1 = -dx * s1 + dy * c1
    drop = h1 - up
    cp1, sp1 = _cam_to_robot(older.camera)
    z1 = fwd1 * cp1 + drop * sp1
    y_cam1 = -fwd1 * sp1 + drop * cp1
    fx1, fy1, cx1, cy1, _, _ = older.camera
    ahead = z1 > _NEAREST * 0.5
    safe_z1 = np.where(ahead, z1, 1.0)
    u1 = cx1 + fx1 * (-left1) / safe_z1
    v1 = cy1 + fy1 * y_cam1 / safe_z1

    iu = np.floor(u1 + 0.5)
    iv = np.floor(v1 + 0.5)
    inside = (
        ahead
        & (iu >= _MARGIN)
        & (iu < cols_px - _MARGIN)
        & (iv >= _MARGIN)
        & (iv < rows_px - _MARGIN)
    )
    iu_i = np.where(inside, iu, _MARGIN).astype(np.intp)
    iv_i = np.where(inside, iv, _MARGIN).astype(np.intp)

    cost, texture = _match_cost(older.grey, iv_i, iu_i, newer.grey, v, u)
    worst = np.iinfo(np.int32).max
    cost = np.where(inside, cost, worst)

    best = np.argmin(cost, axis=1)
    n, d = cost.shape
    idx = np.arange(n)
    best_cost = cost[idx, best]
    steps = np.arange(d)[None, :]
    rival = np.where(np.abs(steps - best[:, None]) > _BASIN, cost, worst).min(axis=1)
    lo = np.clip(best - 1, 0, d - 1)
    hi = np.clip(best + 1, 0, d - 1)
    spread = np.minimum(
        np.hypot(u1[idx, lo] - u1[idx, best], v1[idx, lo] - v1[idx, best]),
        np.hypot(u1[idx, hi] - u1[idx, best], v1[idx, hi] - v1[idx, best]),
    )
    keep = (
        (best > 0)
        & (best < d - 1)
        & inside[idx, lo]
        & inside[idx, hi]
        & (best_cost * 100 < rival * settings.parallax_uniqueness)
        & (best_cost * 100 < texture * settings.parallax_match)
        & (spread >= _MIN_SPREAD_PX)
    )
    depth = np.zeros(newer.grey.shape, dtype=np.float32)
    # the cost's parabola through the best and its neighbours places the match between them
    c0 = cost[idx, lo].astype(np.float64)
    c1 = best_cost.astype(np.float64)
    c2 = cost[idx, hi].astype(np.float64)
    curve = c0 - 2 * c1 + c2
    offset = np.where(curve > 0, 0.5 * (c0 - c2) / np.where(curve > 0, curve, 1.0), 0.0)
    step = inverse[idx, hi] - inverse[idx, best]
    refined = inverse[idx, best] + np.clip(offset, -0.5, 0.5) * step
    depth[v[keep], u[keep]] = (1.0 / refined[keep]).astype(np.float32)
    return _supported(depth, settings)


def _supported(
    depth: npt.NDArray[np.float32], settings: OfflineSettings
) -> npt.NDArray[np.float32]:
    """Keep a point only where neighbours on the stride grid (within two steps) agree with its
    depth: an edge's points run along it at one depth, a false match stands alone."""
    step = settings.depth_stride
    grid = depth[::step, ::step]
    rows, cols = grid.shape
    r = 2
    padded = np.pad(grid, r)
    agree = np.zeros(grid.shape, dtype=np.int32)
    for dv in range(-r, r + 1):
        for du in range(-r, r + 1):
            if dv == 0 and du == 0:
                continue
            other = padded[r + dv : r + dv + rows, r + du : r + du + cols]
            agree += (other > 0) & (np.abs(other - grid) <= grid * 0.1)
    out = np.zeros_like(depth)
    out[::step, ::step] = np.where(agree >= settings.parallax_support, grid, 0.0)
    return out
