"""Did the last skill do anything? Judged from the pose change and from how much the view changed.

VLM-PC asks the model to notice when "the view is exactly the same as before" and the body is
probably stuck. Here that is measured: the pose change over the last skill (from the backend's
execution result, else from the observations' poses) and the mean grey-level change between the
frames before and after it. A forward skill that moved less than a few centimetres, or a turn
that did not rotate, made no progress; without a pose, an unchanged view means the same.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from planner.offline.settings import OfflineSettings
from vlmpc_types import ExecutionResult, Magnitude, Observation, Pose, Skill

#: size of the grey thumbnail compared between frames (small: robust to noise, cheap)
_THUMB = (64, 48)
FORWARD_SKILLS = frozenset({Skill.WALK, Skill.CRAWL, Skill.CLIMB})
TURN_SKILLS = frozenset({Skill.LEFT, Skill.RIGHT})


@dataclass(frozen=True, slots=True)
class StepOutcome:
    """What the previous skill achieved. `progress` is None before the first skill."""

    skill: Skill | None
    magnitude: Magnitude | None
    moved: float | None
    turned: float | None
    image_change: float | None
    progress: bool | None
    fraction: float | None = None

    def describe(self) -> str:
        """One sentence for the reply's analysis."""
        if self.skill is None or self.magnitude is None:
            return "This is the first step; nothing has been tried yet."
        parts = []
        if self.moved is not None:
            parts.append(f"moved {self.moved:.2f} m")
        if self.turned is not None:
            parts.append(f"turned {round(math.degrees(self.turned)) + 0:+d} deg")
        if self.image_change is not None:
            parts.append(f"the view changed {self.image_change * 100:.1f}%")
        measured = ", ".join(parts) if parts else "nothing could be measured"
        verdict = "it made progress" if self.progress else "it made no progress"
        return f"The last action, {self.skill.value} {self.magnitude.value}, {measured}: {verdict}."


def thumbnail(rgb: npt.NDArray[np.uint8]) -> npt.NDArray[np.float32]:
    """Small grey copy of a frame, 0-1, for change detection."""
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    small = cv2.resize(grey, _THUMB, interpolation=cv2.INTER_AREA)
    return np.asarray(small, dtype=np.float32) / 255.0


class ProgressTracker:
    """Remembers the frame and pose at the last decision and judges the step since then."""

    def __init__(self, settings: OfflineSettings) -> None:
        self.settings = settings
        self._thumb: npt.NDArray[np.float32] | None = None
        self._pose: Pose | None = None
        self._skill: Skill | None = None
        self._magnitude: Magnitude | None = None
        self._expected: float | None = None
        self._result: ExecutionResult | None = None

    def copy(self) -> ProgressTracker:
        other = ProgressTracker(self.settings)
        other._thumb, other._pose = self._thumb, self._pose
        other._skill, other._magnitude = self._skill, self._magnitude
        other._expected, other._result = self._expected, self._result
        return other

    def commanded(self, skill: Skill, magnitude: Magnitude, expected_distance: float) -> None:
        """Note the skill just decided and how far it should carry the robot."""
        self._skill, self._magnitude, self._expected = skill, magnitude, expected_distance
        self._result = None

    def executed(self, result: ExecutionResult) -> None:
        """The backend's account of the skill (may differ from the decision)."""
        self._result = result
        self._skill, self._magnitude = result.applied.skill, result.applied.magnitude
        self._expected = abs(result.applied.vx) * result.seconds

    def assess(self, observation: Observation) -> StepOutcome:
        """Judge the step that led to `observation`, then remember this frame as the new base."""
        thumb = thumbnail(observation.rgb)
        change = None
        if self._thumb is not None and self._thumb.shape == thumb.shape:
            change = float(np.mean(np.abs(thumb - self._thumb)))
        before, after = self._pose, observation.pose
        if self._result is not None and self._result.pose_before and self._result.pose_after:
            before, after = self._result.pose_before, self._result.pose_after
        moved = turned = None
        if before is not None and after is not None:
            moved, turned = before.distance_to(after), before.yaw_change_to(after)
        outcome = self._judge(moved, turned, change)
        self._thumb, self._pose, self._result = thumb, observation.pose, None
        return outcome

    def _judge(
        self, moved: float | None, turned: float | None, change: float | None
    ) -> StepOutcome:
        s, skill = self.settings, self._skill
        if skill is None:
            return StepOutcome(None, None, moved, turned, change, None)
        fraction = None
        if skill in TURN_SKILLS and turned is not None:
            wanted = 1.0 if skill is Skill.LEFT else -1.0
            progress = turned * wanted >= s.min_progress_turn
        elif skill not in TURN_SKILLS and moved is not None:
            limit = s.min_progress_distance
            if skill not in FORWARD_SKILLS:
                limit /= 2
            progress = moved >= limit
            if self._expected:
                fraction = min(moved / self._expected, 1.0)
        elif change is not None:
            progress = change >= s.image_change_threshold
        else:
            progress = True
        return StepOutcome(skill, self._magnitude, moved, turned, change, progress, fraction)
