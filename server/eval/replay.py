"""Counterfactual replay: ask another method or model at every decision point of a logged episode.

At step k the re-asked planner sees the frame logged at step k and the history as it would have
been had it been in charge of *this* episode: its own prompts and history policy, the logged
frames before k, and as its earlier answers the decisions that were actually executed (the
logged reply when it names the executed skill, else a reply in the prompts' form made from the
logged reasoning and skill). Only that history is consistent with the frames that followed.

How: the planner is the ordinary `VlmPlanner`, built on a `ReplayClient` that forwards each
query to the real model, keeps the real answer (the counterfactual decision, re-asked once if it
does not parse, as the planner would) and hands the planner the logged answer to build its
history on. Logged steps without motion stay out of the history, as they did in the episode.

Non-model methods (random, offline) are asked the same way through their own planners, told
the logged outcome of each step (`observe_result`). They see the logged depth and intrinsics
when the episode kept them (`runner.keep_depth`); the summary counts the steps without.
"""

from __future__ import annotations

import statistics
from dataclasses import asdict, dataclass, field
from typing import Any

from planner.base import Planner, Usage
from planner.clients.base import Completion, SamplingParams, VlmClient
from planner.errors import PlannerError, ReplyParseError
from planner.messages import Detail, Message
from planner.parsing import parse_reply
from server.db import repository as repo
from server.db.frames import FrameStore
from server.db.models import Episode, Step
from server.eval.logged import logged_observation, pose_of
from server.eval.results import open_sessions
from server.settings import Settings
from vlmpc_types import ExecutionResult, Gait, Magnitude, Observation, Skill, SkillCommand

EXCERPT = 160


class ReplayError(ValueError):
    """The episode or the method to re-ask cannot be replayed (unknown, no frames, bad spec)."""


class ReplayClient(VlmClient):
    """Forwards queries to the real model; answers the planner with the logged decision."""

    def __init__(self, inner: VlmClient) -> None:
        self.inner = inner
        self.provider, self.model, self.base_url = inner.provider, inner.model, inner.base_url
        self.default_sampling = inner.default_sampling
        self.max_images_per_request = inner.max_images_per_request
        self.words = 3
        self.corrective = ""
        self.logged: str | None = None
        self.real: list[Completion] = []
        self._answered = False

    def next_step(self, logged: str | None) -> None:
        self.logged, self.real, self._answered = logged, [], False

    def estimate_image_tokens(self, width: int, height: int, detail: Detail) -> int:
        return self.inner.estimate_image_tokens(width, height, detail)

    async def complete(
        self, messages: list[Message], params: SamplingParams = SamplingParams()
    ) -> Completion:
        if self._answered:  # the planner re-asks after an empty logged answer: keep it local
            return Completion("", Usage(), 0.0, self.model)
        self._answered = True
        first = await self.inner.complete(messages, params)
        self.real.append(first)
        try:
            parse_reply(first.text, self.words)
        except ReplyParseError:
            retry = [*messages, Message.assistant(first.text), Message.user(self.corrective)]
            self.real.append(await self.inner.complete(retry, params))
        return Completion(self.logged or "", Usage(), first.latency_s, self.model)

    async def aclose(self) -> None:
        await self.inner.aclose()


@dataclass(slots=True)
class ReplayStep:
    index: int
    logged_skill: str | None
    logged_magnitude: str | None
    logged_progress: bool | None
    skill: str | None
    magnitude: str | None
    progress: bool | None
    error: str | None
    reply: str
    usage: dict[str, Any]
    latency_s: float

    @property
    def agrees(self) -> bool:
        return self.skill is not None and self.skill == self.logged_skill

    @property
    def agrees_fully(self) -> bool:
        return self.agrees and self.magnitude == self.logged_magnitude

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "agrees": self.agrees, "agrees_fully": self.agrees_fully}


@dataclass(slots=True)
class ReplayResult:
    episode_id: str
    logged_method: str
    logged_model: str | None
    method: str
    model: str | None
    history: str
    steps: list[ReplayStep] = field(default_factory=list)
    depth_missing: int = 0

    def summary(self) -> dict[str, Any]:
        n = len(self.steps)
        usage = Usage()
        for step in self.steps:
            usage.add(Usage(**step.usage))
        both = [s for s in self.steps if s.progress is not None and s.logged_progress is not None]
        latencies = [s.latency_s for s in self.steps]
        return {
            "decision_points": n,
            "skill_agreement": round(sum(s.agrees for s in self.steps) / n, 4) if n else 0.0,
            "full_agreement": round(sum(s.agrees_fully for s in self.steps) / n, 4) if n else 0.0,
            "progress_agreement": (
                round(sum(s.progress == s.logged_progress for s in both) / len(both), 4)
                if both
                else None
            ),
            "unparseable": sum(1 for s in self.steps if s.skill is None),
            "depth_missing": self.depth_missing,
            "tokens": asdict(usage),
            "latency_mean_s": round(statistics.fmean(latencies), 4) if latencies else 0.0,
        }

    def to_dict(self) -> dict[str, Any]:
        return {
            "episode_id": self.episode_id,
            "logged": {"method": self.logged_method, "model": self.logged_model},
            "replayed": {"method": self.method, "model": self.model, "history": self.history},
            "summary": self.summary(),
            "steps": [s.to_dict() for s in self.steps],
        }


def history_reply(step: Step) -> str | None:
    """What the re-asked planner's history holds as its answer at a logged step."""
    if step.skill is None or step.magnitude is None:
        return None
    for raw in reversed(step.raw_reply or []):
        try:
            parsed = parse_reply(raw, 3)
        except ReplyParseError:
            continue
        if (parsed.skill.value, parsed.magnitude.value) == (step.skill, step.magnitude):
            return str(raw)
        break
    word = {True: "yes ", False: "no ", None: ""}[step.progress]
    reasoning = step.reasoning.strip() or f"The robot executed {step.skill} {step.magnitude}."
    return f"{reasoning}\n\n{word}{step.skill} {step.magnitude}"


def logged_result(step: Step) -> ExecutionResult | None:
    """The logged outcome of a step in the form backends report it (for non-model planners)."""
    if step.applied is None:
        return None
    applied = dict(step.applied)
    command = SkillCommand(
        skill=Skill(applied.pop("skill")),
        magnitude=Magnitude(applied.pop("magnitude")),
        gait=Gait(applied.pop("gait")),
        **applied,
    )
    return ExecutionResult(
        applied=command,
        seconds=step.skill_seconds,
        pose_before=pose_of(step.pose_before),
        pose_after=pose_of(step.pose_after),
        stopped=step.stopped,
        moved=step.moved,
        goal_reached=step.goal_reached,
        info={"goal_seen": step.goal_seen},
    )


def _model_client(settings: Settings, spec: str) -> VlmClient:
    from planner.clients.spec import create_client
    from server.planners import client_settings

    try:
        return create_client(client_settings(settings.models, spec))
    except PlannerError as exc:  # a model spec the parser refuses, a missing key
        raise ReplayError(str(exc)) from exc


def _build(
    settings: Settings, episode: Episode, method: str, model: str | None, history: str
) -> tuple[Planner, ReplayClient | None]:
    from planner.history import HistoryPolicy
    from planner.prompts import Task
    from planner.registry import PLANNER_METHODS, build_planner
    from planner.vlm_planner import VlmPlanner

    entry = PLANNER_METHODS.get(method)
    if entry is None or not entry.uses_model:
        from planner.skills import load_skill_table
        from server.errors import ServiceError
        from server.planners import PlannerSpec, default_planners

        spec = PlannerSpec(
            method, None, None, episode.seed, episode.task, load_skill_table("paper"), settings
        )
        try:
            return default_planners().build(spec).planner, None
        except ServiceError as exc:
            raise ReplayError(exc.reason) from exc
    if not model:
        raise ReplayError(f"method {method!r} asks a model: give --model")
    try:
        policy = HistoryPolicy.parse(history)
    except ValueError as exc:
        raise ReplayError(str(exc)) from exc
    client = ReplayClient(_model_client(settings, model))
    examples = settings.models.examples_dir if entry.uses_examples else None
    try:
        planner = build_planner(
            method, client=client, task=Task(goal=episode.task), examples=examples, history=policy
        )
    except (PlannerError, ValueError) as exc:
        raise ReplayError(str(exc)) from exc
    assert isinstance(planner, VlmPlanner)
    client.words, client.corrective = planner.prompts.words, planner.prompts.corrective
    return planner, client


async def replay_episode(
    settings: Settings, episode_id: str, method: str, model: str | None, history: str = "full"
) -> ReplayResult:
    """Re-ask `method` (with `model`) at every logged decision point of the episode."""
    async with open_sessions(settings) as sessions, sessions() as session:
        episode = await repo.get_episode(session, episode_id, with_steps=True)
    if episode is None:
        raise ReplayError(f"no episode {episode_id!r} in {settings.resolved_database_url}")
    steps = [s for s in episode.steps if s.frame is not None]
    if not steps:
        raise ReplayError(f"episode {episode_id} has no logged frames to replay")
    planner, client = _build(settings, episode, method, model, history)
    frames = FrameStore(settings.data_dir)
    result = ReplayResult(episode.id, episode.method, episode.model, method, model, history)
    try:
        for step in steps:
            observation = await logged_observation(frames, step)
            result.depth_missing += observation.depth is None
            result.steps.append(await _ask(planner, client, step, observation))
            if client is None and (executed := logged_result(step)) is not None:
                planner.observe_result(executed)
    finally:
        if client is not None:
            await client.aclose()
    return result


async def _ask(
    planner: Planner, client: ReplayClient | None, step: Step, observation: Observation
) -> ReplayStep:
    logged = (
        step.proposed_skill or step.skill,
        step.proposed_magnitude or step.magnitude,
        step.progress,
    )
    if client is None:
        decision = await planner.decide(observation)
        return ReplayStep(
            step.index,
            *logged,
            decision.skill.value if decision.skill else None,
            decision.magnitude.value if decision.magnitude else None,
            decision.progress,
            decision.error,
            decision.reasoning[:EXCERPT],
            asdict(decision.usage),
            decision.latency_s,
        )
    client.next_step(history_reply(step))
    try:
        await planner.decide(observation)
    except PlannerError as exc:
        raise ReplayError(f"step {step.index}: the model failed: {exc}") from exc
    usage = Usage()
    for completion in client.real:
        usage.add(completion.usage)
    last = client.real[-1]
    skill = magnitude = progress = error = None
    try:
        parsed = parse_reply(last.text, client.words)
        skill, magnitude, progress = parsed.skill.value, parsed.magnitude.value, parsed.progress
    except ReplyParseError as exc:
        error = str(exc)
    return ReplayStep(
        step.index,
        *logged,
        skill,
        magnitude,
        progress,
        error,
        " ".join(last.text.split())[-EXCERPT:],
        asdict(usage),
        sum(c.latency_s for c in client.real),
    )


def replay_table(result: ReplayResult) -> Any:
    """A Rich table of the replay, step by step, with the summary as its caption."""
    from rich.table import Table

    s = result.summary()
    table = Table(
        title=(
            f"replay of {result.episode_id} ({result.logged_method}) as {result.method}"
            + (f" [{result.model}, {result.history}]" if result.model else "")
        ),
        caption=(
            f"{s['decision_points']} decision points: skill agreement {s['skill_agreement']:.0%},"
            f" skill+magnitude {s['full_agreement']:.0%}, {s['unparseable']} unparseable; "
            f"{s['tokens']['prompt_tokens']} prompt + {s['tokens']['completion_tokens']} "
            f"completion tokens, {s['latency_mean_s']:.2f} s per decision"
            + (f"; {s['depth_missing']} steps without logged depth" if s["depth_missing"] else "")
        ),
    )
    for column in ("step", "logged", "replayed", "agree", "reply (end)"):
        table.add_column(column, overflow="fold" if column == "reply (end)" else "ellipsis")
    for step in result.steps:
        replayed = f"{step.skill} {step.magnitude}" if step.skill else f"[red]{step.error}"
        table.add_row(
            str(step.index),
            f"{step.logged_skill} {step.logged_magnitude}",
            replayed,
            "✓" if step.agrees_fully else "skill" if step.agrees else "",
            step.reply[-80:],
        )
    return table
