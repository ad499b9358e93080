"""Who ends an episode as a success: the goal detector, a referee, or the operator.

The goal detector (planner/goal_detector.py) runs on every observation of every method; its
verdict is published as a `goal_verdict` event. What it does next is the episode's success
mode (`runner.success`, or the request's `success`):

- `detector` (sim, emulator): "reached" ends the episode as a success.
- `referee` (sim, emulator; the default): the world's own referee decides — the sim's goal
  check, or the course emulator's `/referee` side channel, watched while skills run, so the
  robot is stopped where the referee saw the toy reached. The detector only reports.
- `operator`: "reached" is a *proposal*. The robot is stopped and stands still, a
  `goal_proposal` event goes out, and the episode waits for the operator's answer
  (REST `POST /api/episodes/{id}/goal`, WebSocket `{"type": "goal", "reached": ...}`, the
  dashboard's "Goal reached? Confirm / Not yet"). Confirm ends it as a success; "not yet"
  carries on, and the detector proposes again only once the robot has moved.

A real Go1 (`go1` backend) is always `operator`: only the operator ends a real episode as a
success. Stop, e-stop and the link's watchdog win over a waiting proposal as over anything.

With no depth from the camera, decisions' reasoning says so (`annotate`), whatever the method.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
import urllib.parse
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Literal, Protocol, TypeVar

import httpx

from planner.base import Decision
from planner.goal_detector import GoalDetector, GoalVerdict
from robot_driver.errors import StaleFrameError
from server.errors import BadRequestError, ConflictError
from server.events import EventBus, GoalAnswerEvent, GoalProposalEvent, GoalVerdictEvent
from server.settings import Settings
from vlmpc_types import Observation, Pose

log = logging.getLogger(__name__)
T = TypeVar("T")

SuccessMode = Literal["detector", "referee", "operator"]
SUCCESS_MODES: tuple[SuccessMode, ...] = ("detector", "referee", "operator")
#: How often the runner asks the course emulator's referee while an episode runs.
REFEREE_PERIOD_S = 0.1
REFEREE_TIMEOUT_S = 2.0
#: After "not yet", the robot must move this far (or turn this much) before a new proposal.
REPROPOSE_DISTANCE = 0.05
REPROPOSE_YAW = 0.1
#: Wall seconds between the camera frames judged during a skill on a backend that does not
#: judge its own (a real Go1, the emulator); the sim judges every 0.1 s of sim time itself.
LIVE_JUDGE_PERIOD_S = 0.1
#: During a skill "reached" must be this far inside the radius: a moving robot's estimate
#: runs a few cm short (0.419 m true at 0.40 judged on the lawn), and a few cm more walked
#: cost a tenth of a second.
LIVE_MARGIN_M = 0.05
NO_DEPTH_NOTE = "(This camera gives no depth image: distances are judged from colour alone.)"


class EpisodeControl(Protocol):
    """What the hook may do to its episode (the runner is one)."""

    id: str
    bus: EventBus

    @property
    def ending(self) -> bool:
        """An end has been asked for (or reached): nothing new should start."""
        ...

    def request_success(self, reason: str) -> None:
        """End as a success after the current step (the first reason to end wins)."""

    async def halt(self) -> None:
        """Leave the robot standing still."""

    async def until_end(self, waiting: asyncio.Future[T]) -> T | None:
        """`waiting`'s result, or None when the episode is asked to end first."""

    async def mark_success(self, reason: str = ...) -> None:
        """Stop the robot now and end as a success (ConflictError once it has ended)."""


@dataclass(frozen=True, slots=True)
class GoalProposal:
    """A detector's "reached" waiting for the operator."""

    step: int
    distance: float | None
    source: str
    reason: str
    proposed_at: float

    def to_dict(self) -> dict[str, object]:
        return {
            "step": self.step,
            "distance_m": None if self.distance is None else round(self.distance, 3),
            "source": self.source,
            "reason": self.reason,
            "proposed_at": self.proposed_at,
        }


class RefereeClient:
    """Reads a course emulator's `/referee` (privileged; never shown to a planner)."""

    def __init__(self, url: str) -> None:
        self.url = url

    async def reached(self, client: httpx.AsyncClient) -> bool:
        response = await client.get(self.url)
        response.raise_for_status()
        return bool(response.json().get("reached"))


#: Backends that drive a real robot: their episodes end as a success only by the operator.
REAL_ROBOTS = ("go1", "go2")


def effective_mode(requested: str, backend: str) -> SuccessMode:
    """A real robot's episodes end as a success only by the operator."""
    if backend in REAL_ROBOTS:
        return "operator"
    if requested not in SUCCESS_MODES:
        raise BadRequestError(
            f"unknown success mode {requested!r}; choose one of {list(SUCCESS_MODES)}",
            field="success",
        )
    return requested


def goal_hook_for(mode: SuccessMode, backend: str, settings: Settings) -> GoalHook:
    """The hook for one episode: an emulator's referee is its course emulator's `/referee`."""
    referee = None
    if backend == "emulator" and mode == "referee":
        parts = urllib.parse.urlsplit(settings.camera.emulator_url)
        referee = RefereeClient(f"{parts.scheme}://{parts.netloc}/referee")
    elif backend == "go2-emulator" and mode == "referee":
        referee = RefereeClient(settings.go2_emulator.referee_url)
    return GoalHook(mode, referee=referee)


class GoalHook:
    """One episode's success policy, called by the runner after each observation."""

    def __init__(
        self,
        mode: SuccessMode,
        *,
        detector: GoalDetector | None = None,
        referee: RefereeClient | None = None,
    ) -> None:
        self.mode = mode
        self.detector = detector or GoalDetector()
        self.referee = referee
        self.pending: GoalProposal | None = None
        self._answer: asyncio.Future[bool] | None = None
        self._declined_at: Pose | None = None
        self._declined = False
        self._watch: asyncio.Task[None] | None = None
        #: a "reached" verdict on a live frame during the current skill
        self.seen: GoalVerdict | None = None
        self._live_reach = self.detector.settings.radius - LIVE_MARGIN_M

    @property
    def trusts_backend_goal(self) -> bool:
        """Whether a backend's own goal check (the sim's) may end the episode."""
        return self.mode == "referee"

    # ------------------------------------------------------------------------ per observation
    def judge(self, observation: Observation) -> asyncio.Future[GoalVerdict]:
        """Start judging `observation` in a thread now, so the detector runs beside the
        frame's encoding rather than after it; `after_observe` takes the verdict."""
        return asyncio.ensure_future(asyncio.to_thread(self.detector.detect, observation))

    async def after_observe(
        self,
        runner: EpisodeControl,
        observation: Observation,
        step: int,
        judging: Awaitable[GoalVerdict] | None = None,
    ) -> bool:
        """Judge the observation (or take the verdict `judge()` started); True when the step
        must end here (the episode is ending)."""
        if self.mode == "referee" and self.referee is not None and self._watch is None:
            self._watch = asyncio.create_task(self._watch_referee(runner), name="goal-referee")
        verdict = await (judging or asyncio.to_thread(self.detector.detect, observation))
        runner.bus.publish(
            GoalVerdictEvent(
                episode_id=runner.id,
                step=step,
                reached=verdict.reached,
                distance_m=None if verdict.distance is None else round(verdict.distance, 3),
                source=verdict.source,
                reason=verdict.reason,
            )
        )
        if not verdict.reached:
            return False
        if self.mode == "detector":
            runner.request_success(f"goal detector: {verdict.reason}")
            return True
        if self.mode == "operator" and self._may_propose(observation.pose):
            return await self._propose(runner, verdict, step, observation.pose)
        return False

    # ------------------------------------------------------------------------ during skills
    @property
    def watches_skills(self) -> bool:
        """Whether the detector also judges frames while skills run (a robot must stop at
        the toy, not walk over it and search for it): always unless the referee decides."""
        return self.mode != "referee"

    def judge_live(self, observation: Observation) -> bool:
        """One frame during a skill (CPU work: off the event loop). A "reached" is kept for
        `after_skill`; the skill is cut short there."""
        verdict = self.detector.detect(observation)
        near = verdict.distance is None or verdict.distance <= self._live_reach
        if verdict.reached and near and self.seen is None:
            self.seen = verdict
        return verdict.reached and near

    async def watch_polling(self, observe: Callable[[], Awaitable[Observation]]) -> None:
        """For a backend that does not judge its own frames: the camera's frames at
        LIVE_JUDGE_PERIOD_S until one shows the goal reached (then this returns). A frame
        older than the camera allows is not judged, and the watch goes on to the next: on a
        busy machine one late frame must not leave the rest of a Walk unwatched (the robot
        would walk over the toy). Any other camera error ends the watch."""
        loop = asyncio.get_running_loop()
        next_at = loop.time()
        while True:
            next_at += LIVE_JUDGE_PERIOD_S
            # Pacing the camera, not synchronising: the frame rate is the point.
            await asyncio.sleep(max(0.0, next_at - loop.time()))
            try:
                observation = await observe()
            except StaleFrameError as exc:
                log.debug("goal watch: a late frame not judged: %s", exc)
                continue
            if await asyncio.to_thread(self.judge_live, observation):
                return

    def after_skill(self, runner: EpisodeControl, step: int, skill: str) -> None:
        """After a skill cut short because a live frame showed the goal: say so (a
        `goal_verdict` event) and, with the detector deciding, end the episode as a success
        after this step. With the operator deciding, the next observation proposes it."""
        verdict, self.seen = self.seen, None
        if verdict is None:
            return
        reason = f"{verdict.reason}, seen during {skill}"
        runner.bus.publish(
            GoalVerdictEvent(
                episode_id=runner.id,
                step=step,
                reached=True,
                distance_m=None if verdict.distance is None else round(verdict.distance, 3),
                source=verdict.source,
                reason=reason,
            )
        )
        if self.mode == "detector":
            runner.request_success(f"goal detector: {reason}")

    def annotate(self, observation: Observation, decision: Decision) -> Decision:
        """Say in the reasoning that the robot's camera gave no depth, when the planner did
        not (observations from a camera name it in `extras["camera"]`)."""
        camera = "camera" in observation.extras
        if camera and observation.depth is None and "depth" not in decision.reasoning.lower():
            decision.reasoning = f"{decision.reasoning} {NO_DEPTH_NOTE}".strip()
        return decision

    # ------------------------------------------------------------------------ the operator
    def _may_propose(self, pose: Pose | None) -> bool:
        if not self._declined:
            return True
        if pose is None or self._declined_at is None:
            self._declined = False  # no odometry: propose again at the next observation
            return False
        moved = self._declined_at.distance_to(pose) >= REPROPOSE_DISTANCE
        turned = abs(self._declined_at.yaw_change_to(pose)) >= REPROPOSE_YAW
        return moved or turned

    async def _propose(
        self, runner: EpisodeControl, verdict: GoalVerdict, step: int, pose: Pose | None
    ) -> bool:
        await runner.halt()
        proposal = GoalProposal(step, verdict.distance, verdict.source, verdict.reason, time.time())
        self.pending = proposal
        self._answer = asyncio.get_running_loop().create_future()
        runner.bus.publish(GoalProposalEvent(episode_id=runner.id, **proposal.to_dict()))  # type: ignore[arg-type]
        log.info("episode %s: goal proposed at step %d: %s", runner.id, step, verdict.reason)
        try:
            reached = await runner.until_end(self._answer)
        finally:
            self.pending, self._answer = None, None
        if reached is None:
            return True  # stopped (or ended otherwise) while the proposal waited
        runner.bus.publish(GoalAnswerEvent(episode_id=runner.id, step=step, reached=reached))
        if reached:
            runner.request_success(f"operator confirmed the goal ({verdict.reason})")
            return True
        self._declined, self._declined_at = True, pose
        return False

    def answer(self, reached: bool) -> None:
        """The operator's answer to the waiting proposal; ConflictError when none waits."""
        if self._answer is None or self._answer.done():
            raise ConflictError("no goal proposal is waiting for the operator")
        self._answer.set_result(reached)

    # ------------------------------------------------------------------------ the referee
    async def _watch_referee(self, runner: EpisodeControl) -> None:
        assert self.referee is not None
        warned = False
        async with httpx.AsyncClient(timeout=REFEREE_TIMEOUT_S) as client:
            while not runner.ending:
                try:
                    if await self.referee.reached(client):
                        await runner.mark_success(reason="goal reached (referee)")
                        return
                except (httpx.HTTPError, ValueError) as exc:
                    if not warned:
                        log.warning("referee %s unavailable: %s", self.referee.url, exc)
                        warned = True
                except ConflictError:
                    return
                # Polling a loopback side channel at a fixed rate, not synchronisation.
                await asyncio.sleep(REFEREE_PERIOD_S)

    async def close(self) -> None:
        task, self._watch = self._watch, None
        if task is not None and task is not asyncio.current_task():
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
