"""What is ahead, judged from one depth + colour frame: free path, step, overhang, wall, the toy.

Depth pixels are lifted into the robot's frame (x forward, y left, z up from the ground under
the robot) with the camera's intrinsics, height and pitch, and binned into a top-down grid that
counts, per cell, points in three height bands: low (a step the Climb gait gets over), middle
(too tall to climb, too low to crawl under) and high (under the walking body's top, above the
crouched body). A corridor as wide as the body is then swept along a fan of headings; the first
cells that block walking, and the bands they hold, say what kind of obstacle that heading meets.
The red toy is an HSV colour blob: its bearing from the pixel column, its distance from depth.

Only the observation's rgb, depth, intrinsics are read; no ground truth.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planner.offline.settings import OfflineSettings
from planner.red_toy import pixels_needed, red_mask
from vlmpc_types import CameraIntrinsics

FloatArray = npt.NDArray[np.float32]

#: nearer than this, a depth return means the lens is covered or pressed against something
_OBSCURED_DEPTH = 0.12
#: share of the frame that must be that near for the camera to count as obscured
_OBSCURED_SHARE = 0.6
#: a distance bin whose obstacle points span less than this in height is a surface, not a face
_RAMP_SPREAD = 0.03
#: a surface within this of the ground level before it continues that ground (a ramp)
_RAMP_STEP = 0.04
#: steepest ground followed across bins with no depth samples between them (~24 degrees)
_MAX_SLOPE = 0.45


class ObstacleKind(enum.StrEnum):
    """What a heading's corridor meets first."""

    NONE = "free"
    CLIMBABLE = "climbable"
    OVERHANG = "overhang"
    LOW_OVERHANG = "low overhang"
    BLOCKED = "blocked"


@dataclass(frozen=True, slots=True)
class PathReport:
    """One heading's corridor: how far it is free and what stops it.

    `heading` is radians from straight ahead (positive left). `distance` is to the first cell
    that blocks walking (or how far the corridor was seen when nothing does). `top` is the
    highest point of that obstacle below the walking clearance, `underside` its lowest point.
    For an overhang, `closed` is how far past its front something too low to crawl under stands
    (seen through the gap beneath it: a dead end), None when the space beneath looks open.
    """

    heading: float
    distance: float
    kind: ObstacleKind
    top: float = 0.0
    underside: float = 0.0
    seen: float = 0.0
    closed: float | None = None


@dataclass(frozen=True, slots=True)
class GoalSighting:
    """The red toy in the image: bearing (rad, positive left), distance (m) when depth knows."""

    bearing: float
    distance: float | None
    pixels: int
    share: float


class CellKind(enum.IntEnum):
    """What a top-down cell holds, ordered by how much it limits the body (local map labels)."""

    UNKNOWN = 0
    FREE = 1
    CLIMB = 2
    CRAWL = 3
    BLOCKED = 4


@dataclass(frozen=True, slots=True)
class CellLabels:
    """The labelled grid cells of one frame, robot frame (metres from the camera: forward, left)."""

    forward: FloatArray
    left: FloatArray
    kind: npt.NDArray[np.uint8]


@dataclass(frozen=True, slots=True)
class Scene:
    """The judgement of one frame."""

    paths: tuple[PathReport, ...]
    goal: GoalSighting | None
    has_depth: bool
    obscured: bool
    cells: CellLabels | None = None
    #: the depth was judged from colour (free floor), not measured
    from_colour: bool = False

    @property
    def ahead(self) -> PathReport:
        """The corridor straight ahead (the scan's middle heading)."""
        return self.paths[len(self.paths) // 2]

    def toward(self, heading: float) -> PathReport:
        """The scanned corridor nearest to `heading`."""
        return min(self.paths, key=lambda p: abs(p.heading - heading))


def camera_model(
    intrinsics: CameraIntrinsics | None, shape: tuple[int, int], settings: OfflineSettings
) -> tuple[float, float, float, float, float, float]:
    """(fx, fy, cx, cy, height, pitch) for an image of `shape`, scaled when sizes differ."""
    rows, cols = shape
    if intrinsics is None:
        fx = (cols / 2) / math.tan(settings.camera_hfov / 2)
        return fx, fx, (cols - 1) / 2, (rows - 1) / 2, settings.camera_height, 0.0
    sx, sy = cols / intrinsics.width, rows / intrinsics.height_px
    height = intrinsics.height if intrinsics.height is not None else settings.camera_height
    return (
        intrinsics.fx * sx,
        intrinsics.fy * sy,
        intrinsics.cx * sx,
        intrinsics.cy * sy,
        height,
        intrinsics.pitch,
    )


@dataclass(frozen=True, slots=True)
class _Grid:
    """Per top-down cell: any return, any ground return, enough obstacle points, their extent."""

    seen: npt.NDArray[np.bool_]
    ground: npt.NDArray[np.bool_]
    occupied: npt.NDArray[np.bool_]
    top: FloatArray
    bottom: FloatArray


@dataclass(frozen=True, slots=True)
class _Corridor:
    """A heading's corridor on the grid: its cells sorted by distance, cut into distance bins."""

    cells: npt.NDArray[np.intp]
    starts: npt.NDArray[np.intp]
    distance: FloatArray


class Perception:
    """Turns frames into `Scene`s; holds the grid geometry so each frame only bins points."""

    def __init__(self, settings: OfflineSettings) -> None:
        self.settings = settings
        s = settings
        self._nx = math.ceil(s.max_range / s.cell_size)
        self._half_ny = math.ceil(s.max_range * 0.8 / s.cell_size)
        self._ny = 2 * self._half_ny
        xs = (np.arange(self._nx, dtype=np.float32) + 0.5) * s.cell_size
        ys = (np.arange(self._ny, dtype=np.float32) - self._half_ny + 0.5) * s.cell_size
        grid_x, grid_y = np.meshgrid(xs, ys, indexing="ij")
        self.headings = np.linspace(-s.scan_half_angle, s.scan_half_angle, s.scan_headings)
        self._corridors: list[_Corridor] = []
        for heading in self.headings:
            along = (grid_x * math.cos(heading) + grid_y * math.sin(heading)).ravel()
            lateral = (-grid_x * math.sin(heading) + grid_y * math.cos(heading)).ravel()
            flat = np.flatnonzero((np.abs(lateral) <= s.corridor_half_width) & (along > 0))
            flat = flat[np.argsort(along[flat], kind="stable")]
            bins = np.floor(along[flat] / s.cell_size).astype(np.intp)
            starts = np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])
            distance = (bins[starts].astype(np.float32)) * s.cell_size
            self._corridors.append(_Corridor(flat, starts, distance))

    def judge(
        self,
        rgb: npt.NDArray[np.uint8],
        depth: FloatArray | None,
        intrinsics: CameraIntrinsics | None,
    ) -> Scene:
        """Judge one frame. Without depth every path is reported unknown-but-free (distance 0
        seen) and the planner relies on its own progress tracking (or on colour:
        `colour_scene.py`)."""
        goal = self.find_goal(rgb, depth, intrinsics)
        if depth is None:
            paths = tuple(
                PathReport(heading=float(h), distance=0.0, kind=ObstacleKind.NONE)
                for h in self.headings
            )
            return Scene(paths=paths, goal=goal, has_depth=False, obscured=False)
        return self.judge_depth(depth, intrinsics, goal)

    def judge_depth(
        self, depth: FloatArray, intrinsics: CameraIntrinsics | None, goal: GoalSighting | None
    ) -> Scene:
        s = self.settings
        fx, fy, cx, cy, cam_h, pitch = camera_model(intrinsics, depth.shape[:2], s)
        step = s.depth_stride
        d = np.asarray(depth[::step, ::step], dtype=np.float32)
        finite = np.isfinite(d)
        near = finite & (d > 0) & (d < _OBSCURED_DEPTH)
        obscured = bool(near.mean() > _OBSCURED_SHARE)
        valid = finite & (d >= _OBSCURED_DEPTH) & (d < s.max_range)
        rows, cols = np.nonzero(valid)
        z_cam = d[rows, cols]
        x_cam = (cols.astype(np.float32) * step - cx) / fx * z_cam
        y_cam = (rows.astype(np.float32) * step - cy) / fy * z_cam
        cos_p, sin_p = math.cos(pitch), math.sin(pitch)
        forward = z_cam * cos_p - y_cam * sin_p
        left = -x_cam
        up = cam_h - (y_cam * cos_p + z_cam * sin_p)

        ix = np.floor(forward / s.cell_size).astype(np.intp)
        iy = np.floor(left / s.cell_size).astype(np.intp) + self._half_ny
        inside = (ix >= 0) & (ix < self._nx) & (iy >= 0) & (iy < self._ny)
        flat, up = ix[inside] * self._ny + iy[inside], up[inside]
        cells = self._nx * self._ny
        obstacle = (up > s.ground_tolerance) & (up < s.walk_clearance)
        seen = np.bincount(flat, minlength=cells)
        count = np.bincount(flat[obstacle], minlength=cells)
        grid = _Grid(
            seen=seen > 0,
            ground=(seen - count) > 0,
            occupied=count >= s.min_points_per_cell,
            top=np.full(cells, -np.inf, dtype=np.float32),
            bottom=np.full(cells, np.inf, dtype=np.float32),
        )
        np.maximum.at(grid.top, flat[obstacle], up[obstacle])
        np.minimum.at(grid.bottom, flat[obstacle], up[obstacle])
        paths = tuple(
            self._sweep(float(h), corridor, grid)
            for h, corridor in zip(self.headings, self._corridors, strict=True)
        )
        on_floor = np.abs(up) <= s.ground_tolerance
        floor = np.bincount(flat[on_floor], minlength=cells) > 0
        lowest = grid.bottom.copy()
        np.minimum.at(lowest, flat[on_floor], up[on_floor])
        highest = grid.top.copy()
        np.maximum.at(highest, flat[on_floor], up[on_floor])
        labels = self._label_cells(grid, floor, lowest, highest)
        return Scene(paths=paths, goal=goal, has_depth=True, obscured=obscured, cells=labels)

    def _label_cells(
        self,
        grid: _Grid,
        floor: npt.NDArray[np.bool_],
        lowest: FloatArray,
        highest: FloatArray,
    ) -> CellLabels:
        """Per cell: bare floor or a flat surface (a ramp, a step's top) is free; a face no
        taller than a climbable step is climbable; a face or underside high enough to crawl
        under is crawlable; any other face blocks. Cells with neither are left unknown.

        A surface is flat within the cell, floor points included (`lowest`, `highest`: over
        floor and obstacle points), and rises from the next cell nearer the camera by no more
        than a ramp does: a step's rounded edge split over two cells is still a face."""
        s = self.settings
        kind = np.zeros(grid.seen.shape, dtype=np.uint8)
        kind[floor] = CellKind.FREE
        occ = grid.occupied
        spread = grid.top - np.minimum(grid.bottom, lowest)
        nearer = np.full(highest.shape, -np.inf, dtype=np.float32)
        nearer[self._ny :] = highest[: -self._ny]
        rise = grid.bottom - nearer
        surface = occ & (spread <= _RAMP_SPREAD) & ~(np.isfinite(nearer) & (rise > _RAMP_STEP))
        kind[surface] = CellKind.FREE
        kind[surface & (grid.bottom >= s.crawl_clearance)] = CellKind.CRAWL
        face = occ & ~surface
        kind[face] = CellKind.BLOCKED
        kind[face & (grid.top <= s.climbable_height)] = CellKind.CLIMB
        kind[face & (grid.bottom >= s.crawl_clearance)] = CellKind.CRAWL
        picked = np.flatnonzero(kind)
        ix, iy = np.divmod(picked, self._ny)
        forward = ((ix + 0.5) * s.cell_size).astype(np.float32)
        left = ((iy - self._half_ny + 0.5) * s.cell_size).astype(np.float32)
        keep = forward <= s.map_range
        return CellLabels(forward[keep], left[keep], kind[picked][keep])

    def _sweep(self, heading: float, corridor: _Corridor, grid: _Grid) -> PathReport:
        """Walk the corridor outward bin by bin, following the ground up and down gentle slopes
        (a ramp's surface is flat within a bin and continues the ground), and judge the first
        bin that rises from the ground by more than a walkable step."""
        s = self.settings
        cells, starts = corridor.cells, corridor.starts
        occupied = grid.occupied[cells]
        top = np.maximum.reduceat(np.where(occupied, grid.top[cells], -np.inf), starts)
        bottom = np.minimum.reduceat(np.where(occupied, grid.bottom[cells], np.inf), starts)
        has_obstacle = np.logical_or.reduceat(occupied, starts)
        has_ground = np.logical_or.reduceat(grid.ground[cells], starts)
        seen_bins = np.flatnonzero(np.logical_or.reduceat(grid.seen[cells], starts))
        seen_far = float(corridor.distance[seen_bins[-1]] + s.cell_size) if seen_bins.size else 0.0
        level, level_at = 0.0, 0.0
        first = -1
        for i in np.flatnonzero(has_obstacle | has_ground):
            here = float(corridor.distance[i])
            if not has_obstacle[i]:
                level, level_at = 0.0, here
                continue
            flat_bin = top[i] - bottom[i] <= _RAMP_SPREAD
            rise = bottom[i] - level
            allowed = s.ground_tolerance + max(_RAMP_STEP, _MAX_SLOPE * (here - level_at))
            if flat_bin and -allowed <= rise <= allowed:
                level, level_at = float(top[i]), here
                continue
            if top[i] - level <= s.ground_tolerance and bottom[i] >= level - _RAMP_STEP:
                continue
            first = int(i)
            break
        if first < 0:
            return PathReport(heading, seen_far, ObstacleKind.NONE, seen=seen_far)
        front = float(corridor.distance[first])
        window = (corridor.distance >= front) & (corridor.distance <= front + s.obstacle_depth)
        window &= has_obstacle
        highest = float(top[window].max()) - level
        lowest = float(bottom[window].min()) - level
        closed = None
        if lowest >= s.crawl_clearance:
            kind = ObstacleKind.OVERHANG
            beyond = (corridor.distance > front + s.obstacle_depth) & has_obstacle
            beyond &= corridor.distance <= front + s.dead_end_depth
            beyond &= bottom - level < s.crawl_clearance
            if beyond.any():
                closed = float(corridor.distance[np.flatnonzero(beyond)[0]]) - front
        elif highest <= s.climbable_height:
            kind = ObstacleKind.CLIMBABLE
        elif lowest > s.climbable_height:
            kind = ObstacleKind.LOW_OVERHANG
        else:
            kind = ObstacleKind.BLOCKED
        return PathReport(heading, front, kind, highest, lowest, seen_far, closed)

    def find_goal(
        self,
        rgb: npt.NDArray[np.uint8],
        depth: FloatArray | None,
        intrinsics: CameraIntrinsics | None,
        measured: bool = True,
    ) -> GoalSighting | None:
        """The red toy as a colour blob, or None when too few pixels are red enough. With a
        measured depth image only red within `goal_max_height` of the floor counts (the toy
        lies on the floor; a red stool's seat does not)."""
        s = self.settings
        mask = red_mask(
            rgb, s.goal_hue_low, s.goal_hue_high, s.goal_min_saturation, s.goal_min_value
        )
        rows_n, cols_n = mask.shape
        needed = pixels_needed(s.goal_min_pixels, mask.shape)
        pixels = int(np.count_nonzero(mask))
        if pixels < needed:
            return None
        rows, cols = np.nonzero(mask)
        fx, fy, cx, cy, cam_h, pitch = camera_model(intrinsics, (rows_n, cols_n), s)
        if depth is not None and depth.shape[:2] == mask.shape and measured:
            # the toy lies on the floor: red seen higher up is something else (a red stool)
            z = depth[rows, cols]
            slope = (rows.astype(np.float32) - cy) / fy
            up = cam_h - (slope * math.cos(pitch) + math.sin(pitch)) * z
            low = np.isfinite(z) & (z > 0) & (up <= s.goal_max_height)
            if int(np.count_nonzero(low)) < needed:
                return None
            rows, cols = rows[low], cols[low]
            pixels = int(rows.size)
        u = float(np.median(cols))
        bearing = math.atan2(-(u - cx), fx)
        distance: float | None = None
        if depth is not None and depth.shape[:2] == mask.shape:
            values = depth[rows, cols]
            values = values[np.isfinite(values) & (values > 0) & (values < s.max_range * 2)]
            if values.size:
                distance = float(np.median(values)) / max(math.cos(bearing), 0.2)
        return GoalSighting(
            bearing=bearing, distance=distance, pixels=pixels, share=pixels / mask.size
        )
