"""`OfflinePlanner`: the no-model baseline, a `Planner` like the VLM methods.

It reads only what a real Go1 has — the head camera's colour image, depth when the camera
gives it, the intrinsics and mount of that camera, and the pose/odometry — and answers in the
VLM-PC reply form. It is a baseline to report beside the VLM methods, never a VLM
(`uses_model = False`).

`decide_sync` does the work (a few milliseconds of numpy at 320x240). `decide` runs it in a
worker thread on a copy of the episode state and commits the new state only when it returns, so
cancelling `decide` (an operator stop) leaves the planner as it was before the call.
"""

from __future__ import annotations

import asyncio
import logging
import time
from dataclasses import dataclass

from planner.base import Decision, Planner
from planner.offline.colour_scene import ColourPerception, FloorColours
from planner.offline.mapping import update_map
from planner.offline.memory import Memory
from planner.offline.perception import Perception
from planner.offline.progress import TURN_SKILLS, ProgressTracker
from planner.offline.reply import compose
from planner.offline.settings import OfflineSettings
from planner.offline.strategy import Strategy
from planner.skills import SkillTable, load_skill_table
from vlmpc_types import ExecutionResult, Observation, Skill

logger = logging.getLogger(__name__)


@dataclass(slots=True)
class _State:
    memory: Memory
    tracker: ProgressTracker
    floor: FloorColours

    def copy(self) -> _State:
        return _State(self.memory.copy(), self.tracker.copy(), self.floor.copy())


class OfflinePlanner(Planner):
    """Depth + colour judgement, progress tracking and a strategy memory; no model."""

    method = "offline"
    uses_model = False

    def __init__(
        self, settings: OfflineSettings | None = None, skills: SkillTable | None = None
    ) -> None:
        self.settings = settings or OfflineSettings()
        self.skills = skills or load_skill_table("paper")
        self._perception = Perception(self.settings)
        self._colour = ColourPerception(self.settings)
        self._strategy = Strategy(self.settings, self.skills)
        self._state = self._fresh()

    def _fresh(self) -> _State:
        return _State(Memory(), ProgressTracker(self.settings), FloorColours())

    def reset(self) -> None:
        self._state = self._fresh()

    async def decide(self, observation: Observation) -> Decision:
        """Decide in a worker thread; the episode state changes only if this call completes."""
        decision, state = await asyncio.to_thread(self._think, self._state.copy(), observation)
        self._state = state
        return decision

    def decide_sync(self, observation: Observation) -> Decision:
        """The same decision, in the caller's thread (tests, benchmarks, sync drivers)."""
        decision, self._state = self._think(self._state, observation)
        return decision

    def observe_result(self, result: ExecutionResult) -> None:
        """Use the backend's account of the skill (applied command, poses before and after)."""
        self._state.tracker.executed(result)

    def _think(self, state: _State, observation: Observation) -> tuple[Decision, _State]:
        started = time.perf_counter()
        memory, tracker = state.memory, state.tracker
        outcome = tracker.assess(observation)
        memory.update(observation.pose, outcome, self._nominal(memory))
        depth = observation.depth if self.settings.use_depth else None
        if depth is None and self.settings.floor_from_colour:
            pose = (memory.x, memory.y, memory.yaw)
            scene = self._colour.judge(
                observation.rgb, observation.intrinsics, state.floor, pose, outcome
            )
        else:
            scene = self._perception.judge(observation.rgb, depth, observation.intrinsics)
        if scene.goal is not None:
            memory.saw_goal(scene.goal.bearing, scene.goal.distance, self.settings.camera_forward)
        elif memory.forget_goal_if_reached(self.settings.camera_forward, self.settings.goal_radius):
            logger.debug("offline step %d: at the toy's remembered place, no toy", memory.step)
        if self.settings.use_local_map and scene.cells is not None:
            update_map(memory, scene.cells, outcome, self.settings, scene.from_colour)
        choice = self._strategy.choose(scene, memory)
        text = compose(choice, outcome, scene, memory)
        if choice.crawl_needed is not None and memory.crawled < self.settings.crawled_under:
            memory.crawl_needed = choice.crawl_needed
        if choice.turn_side is not None:
            memory.turn_side = choice.turn_side
        elif choice.skill is Skill.WALK and abs(memory.heading) < self.settings.heading_tolerance:
            memory.turn_side = 0
        memory.commit, memory.commit_goal = choice.follow, memory.goal_xy
        memory.record(choice.skill, choice.magnitude, choice.plan)
        tracker.commanded(
            choice.skill,
            choice.magnitude,
            self._strategy.distance(choice.skill, choice.magnitude),
        )
        progress = outcome.progress is not False
        decision = Decision(
            skill=choice.skill,
            magnitude=choice.magnitude,
            progress=progress,
            reasoning=text.rsplit("\n", 1)[0].strip(),
            plan=[(step.skill, step.magnitude) for step in choice.plan],
            raw=[text],
            latency_s=time.perf_counter() - started,
        )
        logger.debug(
            "offline step %d: %s %s (%s)",
            memory.step,
            choice.skill,
            choice.magnitude,
            choice.reason,
        )
        return decision, state

    def _nominal(self, memory: Memory) -> tuple[float, float]:
        """(distance, yaw) the last skill would give unobstructed, for dead reckoning."""
        last = memory.last
        if last is None:
            return 0.0, 0.0
        skill, magnitude = last
        command = self.skills.command(skill, magnitude)
        if skill in TURN_SKILLS:
            return 0.0, command.yaw_speed * command.duration
        return command.vx * command.duration, 0.0
