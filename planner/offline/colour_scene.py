"""Judging a frame without depth (a webcam): the floor and what stands on it from colour.

`floor.py` turns the colour image into a depth image (floor on the ground plane, a face where
the floor's colour ends, as tall as its colour run); the depth perception then reads it
unchanged, with `colour_climbable_height` for what is climbable (the top of a deep low
obstacle, a cushion or a curb, is seen at its far edge, which makes it look taller than it is).

The floor's colours are the strip's in front of the feet, the start's, and every colour the
body has since walked over (`FloorColours`): a curb or a dirt hill climbed onto changes the
strip's colours, and the lawn beyond is still floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from planner.offline.floor import colour_index, depth_from_colour, strip_colours, to_hsv
from planner.offline.perception import Perception, Scene, camera_model
from planner.offline.progress import StepOutcome
from planner.offline.settings import OfflineSettings
from vlmpc_types import CameraIntrinsics, Skill


@dataclass(slots=True)
class FloorColours:
    """Histogram bins known to be floor, and the last frame's strip until the body walks over it."""

    known: npt.NDArray[np.bool_] | None = None
    pending: npt.NDArray[np.bool_] | None = None
    at: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def copy(self) -> FloorColours:
        known = None if self.known is None else self.known.copy()
        pending = None if self.pending is None else self.pending.copy()
        return FloorColours(known, pending, self.at)

    def learn(self, pose: tuple[float, float, float], walked: bool, distance: float) -> None:
        """The waiting strip is floor once a walk has carried the body `distance` along the
        heading it was seen from (over that strip)."""
        if self.pending is None or not walked:
            return
        x0, y0, yaw0 = self.at
        along = (pose[0] - x0) * math.cos(yaw0) + (pose[1] - y0) * math.sin(yaw0)
        if along >= distance:
            self.known = self.pending if self.known is None else self.known | self.pending

    def wait(self, strip: npt.NDArray[np.bool_], pose: tuple[float, float, float]) -> None:
        """This frame's strip, to be learned once walked over; the first frame's is the floor
        the body starts on, known at once (after a climb onto a dirt hill, the lawn beyond is
        still floor)."""
        if self.pending is None and self.known is None:
            self.known = strip.copy()
        self.pending, self.at = strip, pose


class ColourPerception:
    """Scenes from colour alone, judged by a `Perception` with the colour climbable height."""

    def __init__(self, settings: OfflineSettings) -> None:
        self.settings = settings
        judged = settings.model_copy(update={"climbable_height": settings.colour_climbable_height})
        self.perception = Perception(judged)

    def judge(
        self,
        rgb: npt.NDArray[np.uint8],
        intrinsics: CameraIntrinsics | None,
        colours: FloorColours,
        pose: tuple[float, float, float],
        outcome: StepOutcome,
    ) -> Scene:
        """Judge one frame from colour, learning the floor's colours as the body walks."""
        walked = outcome.skill is Skill.WALK and outcome.progress is not False
        colours.learn(pose, walked, self.settings.colour_learn_distance)
        hsv = to_hsv(rgb)
        index = colour_index(hsv)
        colours.wait(strip_colours(index), pose)
        camera = camera_model(intrinsics, rgb.shape[:2], self.settings)
        depth = depth_from_colour(hsv, index, camera, self.settings, colours.known)
        goal = self.perception.find_goal(rgb, depth, intrinsics, measured=False)
        scene = self.perception.judge_depth(depth, intrinsics, goal)
        return replace(scene, from_colour=True, obscured=False)
