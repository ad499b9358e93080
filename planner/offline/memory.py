"""The offline planner's episode memory: where it is, what it tried where, and its current plan.

VLM-PC keeps this in the model's conversation; here it is explicit. The pose comes from the
observations (odometry) when the backend gives one, else from dead reckoning of the skills that
made progress. Failures are remembered with the place they happened, so a strategy that did not
work at one obstacle is not retried there, while it stays available elsewhere.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

from planner.offline.localmap import LocalMap
from planner.offline.progress import FORWARD_SKILLS, StepOutcome
from vlmpc_types import Magnitude, Pose, Skill


@dataclass(frozen=True, slots=True)
class PlanStep:
    """One step of the multi-step plan, with the reason it is there."""

    skill: Skill
    magnitude: Magnitude
    why: str


@dataclass(frozen=True, slots=True)
class Failure:
    """A skill that made no progress at a place (odometry frame)."""

    x: float
    y: float
    skill: Skill
    step: int


def wrap(angle: float) -> float:
    """Angle in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


@dataclass(slots=True)
class Memory:
    """Everything the planner carries from one step to the next."""

    step: int = 0
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    start_yaw: float | None = None
    streak: int = 0
    failures: list[Failure] = field(default_factory=list)
    plan: list[PlanStep] = field(default_factory=list)
    history: list[tuple[Skill, Magnitude, bool | None]] = field(default_factory=list)
    banned: Skill | None = None
    turn_side: int = 0
    crawled: float = 0.0
    crawl_needed: float = 0.0
    advanced_since_turn: float = 0.0
    start_x: float = 0.0
    start_y: float = 0.0
    goal_xy: tuple[float, float] | None = None
    goal_step: int = -1
    crawl_entry: tuple[float, float] | None = None
    last_outcome: StepOutcome | None = None
    local_map: LocalMap | None = None
    #: the body's position at each decision (loop detection)
    trail: list[tuple[float, float]] = field(default_factory=list)
    #: the move a turn was chosen for: taken next unless the map has turned against it
    commit: tuple[Skill, Magnitude] | None = None
    #: the toy's believed place when that turn was chosen (None: it was not known)
    commit_goal: tuple[float, float] | None = None
    #: rungs of the recovery ladder still to try, once a loop without motion was seen
    recovery: list[PlanStep] = field(default_factory=list)
    #: the step the last ladder started or ended (the loop detector rests a window after it)
    recovered_at: int = -1000
    #: where the last ladder was climbed and how many of its rungs were used there
    ladder_place: tuple[float, float] | None = None
    ladder_used: int = 0
    #: searching for the toy (see search.py), and the place being gone to look at
    searching: bool = False
    #: places the toy was believed to be and was not (a red thing that is not the toy)
    false_goals: list[tuple[float, float]] = field(default_factory=list)
    search_xy: tuple[float, float] | None = None

    def copy(self) -> Memory:
        return copy.deepcopy(self)

    @property
    def heading(self) -> float:
        """Current yaw relative to the start direction (positive: turned left)."""
        return wrap(self.yaw - (self.start_yaw or 0.0))

    @property
    def lateral(self) -> float:
        """Signed offset from the line through the start along the start direction (left +)."""
        yaw0 = self.start_yaw or 0.0
        dx, dy = self.x - self.start_x, self.y - self.start_y
        return -dx * math.sin(yaw0) + dy * math.cos(yaw0)

    def target_heading(self, goal_memory_steps: int, pursuit: float, max_cut: float) -> float:
        """Where to head, relative to the current yaw: toward where the toy was seen lately,
        else back onto the start line `pursuit` metres ahead (the task: make progress in the
        starting direction, where the toy is), cutting back at most `max_cut` radians."""
        if self.goal_xy is not None and self.step - self.goal_step <= goal_memory_steps:
            gx, gy = self.goal_xy
            return wrap(math.atan2(gy - self.y, gx - self.x) - self.yaw)
        cut = max(-max_cut, min(max_cut, math.atan2(-self.lateral, pursuit)))
        return wrap((self.start_yaw or 0.0) + cut - self.yaw)

    def saw_goal(self, bearing: float, distance: float | None, camera: float = 0.0) -> None:
        """Place the toy seen at `bearing`, `distance` from a camera `camera` ahead of the pose."""
        reach = distance if distance is not None else 2.0
        yaw = self.yaw + bearing
        cx, cy = self.x + camera * math.cos(self.yaw), self.y + camera * math.sin(self.yaw)
        goal = (cx + reach * math.cos(yaw), cy + reach * math.sin(yaw))
        if any(math.hypot(goal[0] - fx, goal[1] - fy) < 0.5 for fx, fy in self.false_goals):
            return
        self.goal_xy = goal
        self.goal_step = self.step

    def forget_goal_if_reached(self, camera: float, radius: float) -> bool:
        """The head is at the toy's remembered place and the episode goes on, so the toy is not
        there (its distance was misread): forget the place and search again. True if forgotten."""
        if self.goal_xy is None:
            return False
        hx, hy = self.x + camera * math.cos(self.yaw), self.y + camera * math.sin(self.yaw)
        if math.hypot(self.goal_xy[0] - hx, self.goal_xy[1] - hy) > radius:
            return False
        self.false_goals.append(self.goal_xy)
        self.goal_xy = None
        return True

    @property
    def last(self) -> tuple[Skill, Magnitude] | None:
        return (self.history[-1][0], self.history[-1][1]) if self.history else None

    def update(self, pose: Pose | None, outcome: StepOutcome, nominal: tuple[float, float]) -> None:
        """Fold in the step that just ended. `nominal` is the (distance, yaw) the last skill
        would produce unobstructed, used for dead reckoning when there is no pose."""
        if pose is not None:
            self.x, self.y, self.yaw = pose.x, pose.y, pose.yaw
        elif outcome.skill is not None and outcome.progress is not False:
            distance, turn = nominal
            self.yaw = wrap(self.yaw + turn)
            self.x += distance * math.cos(self.yaw)
            self.y += distance * math.sin(self.yaw)
        if self.start_yaw is None:
            self.start_yaw, self.start_x, self.start_y = self.yaw, self.x, self.y
        if self.history and outcome.progress is not None:
            skill, magnitude, _ = self.history[-1]
            self.history[-1] = (skill, magnitude, outcome.progress)
        self.last_outcome = outcome
        if outcome.skill is None:
            return
        if outcome.progress is False:
            self.streak += 1
            self.failures.append(Failure(self.x, self.y, outcome.skill, self.step))
        else:
            self.streak = 0
        moved = outcome.moved if outcome.moved is not None else nominal[0]
        if outcome.skill is Skill.CRAWL:
            self.crawled += moved
            if self.crawl_entry is None:
                back = (moved * math.cos(self.yaw), moved * math.sin(self.yaw))
                self.crawl_entry = (self.x - back[0], self.y - back[1])
        elif outcome.skill in FORWARD_SKILLS and outcome.progress:
            self.crawled, self.crawl_entry = 0.0, None
        if outcome.skill in FORWARD_SKILLS and outcome.progress:
            self.advanced_since_turn += moved
        elif outcome.skill in (Skill.LEFT, Skill.RIGHT) and outcome.progress:
            self.advanced_since_turn = 0.0
        if outcome.skill is Skill.BACKWARD:
            self.crawled = max(0.0, self.crawled - moved)
            if self.crawled == 0.0 and self.crawl_entry is not None:
                self.failures.append(Failure(*self.crawl_entry, Skill.CRAWL, self.step))
                self.crawl_entry = None

    def failed_here(self, skill: Skill, radius: float, within_steps: int = 1000) -> int:
        """How often `skill` made no progress near the current place."""
        return sum(
            1
            for f in self.failures
            if f.skill is skill
            and math.hypot(f.x - self.x, f.y - self.y) <= radius
            and self.step - f.step <= within_steps
        )

    def record(self, skill: Skill, magnitude: Magnitude, plan: list[PlanStep]) -> None:
        """The decision just taken: remember it, its plan, and what Backward rules out next."""
        last = self.last
        if skill is Skill.BACKWARD:
            if last is not None and last[0] is not Skill.BACKWARD:
                self.banned = last[0]
        else:
            self.banned = None
        self.history.append((skill, magnitude, None))
        self.trail.append((self.x, self.y))
        self.plan = plan
        self.step += 1
