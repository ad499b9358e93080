"""Goal detector: is the red toy within the success radius ahead of the robot's head?

It reads only what a robot's sensors give — the colour image, aligned depth when the camera
has it, the intrinsics and the odometry pose — never a referee. It runs on every observation
of every method, beside the planner; what its verdict does depends on who may end an episode
(server/runner/goal.py): on a real Go1 it only proposes success to the operator.

How the toy's place is found, best first:
1. `depth`: the red pixels (an HSV blob, as the offline planner sees the toy) are lifted into
   the robot frame with the intrinsics and the camera's height and pitch; the toy is at the
   median of their ground positions.
2. `colour`: without depth, the blob's lowest row is where the toy meets the floor; the ray
   through it, cut with the ground plane, gives the distance.
3. `memory`: near the robot the toy drops below the bottom of the image (a D435 on the head
   sees the floor from ~0.5 m). The last sighting is kept in the odometry frame; when the toy
   is no longer seen, odometry says where it now is relative to the head, and a toy that
   should lie within the radius but out of view counts as reached. A sighting is forgotten
   once odometry has run `memory_travel` since it, or when it was farther than
   `memory_range` (odometry drifts); standing still keeps it.

The head point is `head_ahead` in front of the camera (the sim's success point; the camera
sits 1.5 cm behind the head's front); the radius is the task's, not a referee's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from planner.red_toy import pixels_needed, red_mask
from vlmpc_types import CameraIntrinsics, Observation, Pose


class GoalDetectorSettings(BaseModel):
    """Thresholds of the detector; the colour bounds are the offline planner's toy colour."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    radius: float = Field(default=0.4, gt=0, description="The task's success radius (m).")
    head_ahead: float = Field(default=0.015, description="Head point ahead of the camera (m).")
    hue_low: int = Field(default=8, ge=0, le=180, description="Red: hue <= this, or...")
    hue_high: int = Field(default=172, ge=0, le=180, description="...hue >= this (OpenCV).")
    min_saturation: int = Field(default=130, ge=0, le=255)
    min_value: int = Field(default=70, ge=0, le=255)
    min_pixels: int = Field(default=12, ge=1, description="Fewest red pixels at 320x240.")
    toy_half_depth: float = Field(
        default=0.03, ge=0, description="Seen surface to toy centre (m): the toy's half width."
    )
    toy_length: float = Field(
        default=0.24, gt=0, description="The toy's longest side (m), for a toy cut by the frame."
    )
    camera_height: float = Field(default=0.30, gt=0, description="When the camera does not say.")
    camera_pitch: float = Field(
        default=math.radians(10.0), description="Downward tilt when the camera does not say."
    )
    camera_hfov: float = Field(default=math.radians(69.4), gt=0, description="Without intrinsics.")
    max_range: float = Field(default=8.0, gt=0, description="Farther depth is no return.")
    memory_range: float = Field(
        default=2.0, ge=0, description="Only sightings this near are remembered (m)."
    )
    memory_travel: float = Field(
        default=1.5,
        ge=0,
        description="A sighting is trusted until odometry has run this far since (m): "
        "standing still keeps it, walking on lets drift grow.",
    )


@dataclass(frozen=True, slots=True)
class GoalVerdict:
    """One observation's verdict: reached or not, the toy's estimated place, and why."""

    reached: bool
    #: head-to-toy distance (m) when the toy's place is known
    distance: float | None
    #: bearing of the toy from straight ahead (rad, positive left)
    bearing: float | None
    #: depth, colour, memory, or none (no toy found)
    source: str
    pixels: int = 0

    @property
    def reason(self) -> str:
        if self.distance is None:
            return "the red toy is not in view" if self.source == "none" else "toy distance unknown"
        where = f"{self.distance:.2f} m from the head"
        if self.bearing is not None:
            where += f", {math.degrees(self.bearing):+.0f} deg"
        verdict = "within" if self.reached else "outside"
        return f"toy {where} ({self.source}): {verdict} the success radius"


@dataclass(frozen=True, slots=True)
class _Camera:
    fx: float
    fy: float
    cx: float
    cy: float
    height: float
    pitch: float


@dataclass(frozen=True, slots=True)
class _Sighting:
    x: float  # odometry frame
    y: float
    #: odometry travel since the sighting (m)
    travel: float
    #: the pose at the latest observation, to add up travel
    pose: Pose


class GoalDetector:
    """One episode's detector (it remembers the last sighting): `detect(observation)`."""

    def __init__(self, settings: GoalDetectorSettings | None = None) -> None:
        self.settings = settings or GoalDetectorSettings()
        self._last: _Sighting | None = None
        self._bottom_row = 0

    def reset(self) -> None:
        self._last = None

    def detect(self, observation: Observation) -> GoalVerdict:
        """The verdict for one observation (CPU work: run it off the event loop)."""
        s = self.settings
        rgb = observation.rgb
        camera = _camera(observation.intrinsics, rgb.shape[:2], s)
        self._bottom_row = rgb.shape[0] - 2
        mask = self._mask(rgb)
        pixels = int(np.count_nonzero(mask))
        needed = pixels_needed(s.min_pixels, mask.shape)
        place: tuple[float, float] | None = None
        source = "none"
        if pixels >= needed:
            rows, cols = np.nonzero(mask)
            if observation.depth is not None and observation.depth.shape == mask.shape:
                place = self._from_depth(observation.depth, rows, cols, camera)
                source = "depth" if place is not None else source
            if place is None:
                place = self._from_floor(rows, cols, camera)
                source = "colour" if place is not None else "colour (above the horizon)"
        if place is not None:
            self._remember(place, observation.pose)
            return self._verdict(place, source, pixels)
        remembered = self._recall(observation.pose, camera, rgb.shape[:2])
        if remembered is not None:
            return self._verdict(remembered, "memory", pixels)
        return GoalVerdict(False, None, None, source, pixels)

    # --- finding the toy ---------------------------------------------------------------------
    def _mask(self, rgb: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
        s = self.settings
        return red_mask(rgb, s.hue_low, s.hue_high, s.min_saturation, s.min_value)

    def _from_depth(
        self,
        depth: npt.NDArray[np.float32],
        rows: npt.NDArray[np.intp],
        cols: npt.NDArray[np.intp],
        cam: _Camera,
    ) -> tuple[float, float] | None:
        d = depth[rows, cols].astype(np.float64)
        valid = np.isfinite(d) & (d > 0) & (d < self.settings.max_range)
        if np.count_nonzero(valid) < 3:
            return None
        d, u, v = d[valid], cols[valid], rows[valid]
        right = (u - cam.cx) / cam.fx * d
        down = (v - cam.cy) / cam.fy * d
        cos_p, sin_p = math.cos(cam.pitch), math.sin(cam.pitch)
        forward = d * cos_p - down * sin_p
        left = -right
        y = float(np.median(left))
        if int(rows.max()) >= self._bottom_row:
            # Cut by the bottom of the frame: only the toy's far part is seen, so its centre
            # lies half the toy's extent along the view before the far end. That extent
            # follows from how wide it looks across the view (a bone lying across is short).
            s = self.settings
            wide = min(float(np.percentile(left, 95) - np.percentile(left, 5)), s.toy_length)
            along = max(2 * s.toy_half_depth, math.sqrt(s.toy_length**2 - wide**2))
            return float(np.percentile(forward, 95)) - along / 2, y
        x = float(np.median(forward))
        # the camera sees the toy's near side: its centre lies half a toy farther on
        reach = math.hypot(x, y)
        if reach > 1e-6:
            scale = (reach + self.settings.toy_half_depth) / reach
            x, y = x * scale, y * scale
        return x, y

    def _from_floor(
        self, rows: npt.NDArray[np.intp], cols: npt.NDArray[np.intp], cam: _Camera
    ) -> tuple[float, float] | None:
        v = float(np.percentile(rows, 98))
        u = float(np.median(cols))
        ray_down = (v - cam.cy) / cam.fy
        ray_right = (u - cam.cx) / cam.fx
        cos_p, sin_p = math.cos(cam.pitch), math.sin(cam.pitch)
        down = ray_down * cos_p + sin_p
        if down <= 1e-3:
            return None  # the blob's bottom is at or above the horizon: not on the floor
        t = cam.height / down
        forward = t * (cos_p - ray_down * sin_p)
        return forward + self.settings.toy_half_depth, -t * ray_right

    # --- memory ----------------------------------------------------------------------------
    def _remember(self, place: tuple[float, float], pose: Pose | None) -> None:
        if pose is None or math.hypot(*place) > self.settings.memory_range:
            self._last = None
            return
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        x, y = place
        self._last = _Sighting(pose.x + c * x - s * y, pose.y + s * x + c * y, 0.0, pose)

    def _recall(
        self, pose: Pose | None, cam: _Camera, shape: tuple[int, ...]
    ) -> tuple[float, float] | None:
        last = self._last
        if last is None or pose is None:
            return None
        travel = last.travel + last.pose.distance_to(pose)
        if travel > self.settings.memory_travel:
            self._last = None
            return None
        self._last = _Sighting(last.x, last.y, travel, pose)
        dx, dy = last.x - pose.x, last.y - pose.y
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        x, y = c * dx + s * dy, -s * dx + c * dy
        if self._in_view(x, y, cam, shape):
            return None  # it should be seen and is not: the memory is wrong
        return x, y

    @staticmethod
    def _in_view(x: float, y: float, cam: _Camera, shape: tuple[int, ...]) -> bool:
        """Would a point on the floor at (x, y) in the robot frame be inside the image?"""
        cos_p, sin_p = math.cos(cam.pitch), math.sin(cam.pitch)
        z = -cam.height
        depth = x * cos_p - z * sin_p
        if depth <= 0:
            return False
        down = -(z * cos_p + x * sin_p)
        u = cam.cx - cam.fx * y / depth
        v = cam.cy + cam.fy * down / depth
        rows, cols = shape[0], shape[1]
        return 0 <= u < cols and 0 <= v < rows

    def _verdict(self, place: tuple[float, float], source: str, pixels: int) -> GoalVerdict:
        x, y = place
        distance = math.hypot(x - self.settings.head_ahead, y)
        bearing = math.atan2(y, x)
        return GoalVerdict(distance <= self.settings.radius, distance, bearing, source, pixels)


def _camera(
    intrinsics: CameraIntrinsics | None, shape: tuple[int, ...], s: GoalDetectorSettings
) -> _Camera:
    rows, cols = shape[0], shape[1]
    if intrinsics is None:
        fx = (cols / 2) / math.tan(s.camera_hfov / 2)
        return _Camera(fx, fx, (cols - 1) / 2, (rows - 1) / 2, s.camera_height, s.camera_pitch)
    sx, sy = cols / intrinsics.width, rows / intrinsics.height_px
    known = intrinsics.height is not None
    return _Camera(
        intrinsics.fx * sx,
        intrinsics.fy * sy,
        intrinsics.cx * sx,
        intrinsics.cy * sy,
        intrinsics.height if intrinsics.height is not None else s.camera_height,
        intrinsics.pitch if known else s.camera_pitch,
    )
