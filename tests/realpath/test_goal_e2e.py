"""The goal detector end to end on loopback: course emulator + service + driver + camera + referee.

Everything is real: the course emulator (MuJoCo, UDP HighState, RGB-D over HTTP, `/referee`),
uvicorn with the service, the Go1 driver and the RGB-D camera, and the goal detector. The
robot is placed 0.85 m in front of the toy, facing it; the planner is a script of Crawl Small
(0.6 m each), so the first observation sees the toy ahead and the second is at the toy, out of
the camera's view below the head (the detector's odometry memory knows it is there).

- `emulator` with `success = "detector"`: the detector ends the episode, and the referee
  (which the planner never sees) agrees the toy was reached.
- `go1` pointed at the emulator: the same "reached" is only a proposal; the robot stands still
  while it waits, an answer needs the token, "not yet" carries on, a stop still wins, and
  only the operator's confirmation makes it a success.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from planner.base import Decision
from robot_driver.go1.codec import HighCmd, Mode
from robot_driver.go1.course_emulator import CourseEmulator
from robot_driver.sim import robot_model as rm
from server.events import (
    DecisionEvent,
    EpisodeStateEvent,
    GoalAnswerEvent,
    GoalProposalEvent,
    Subscription,
)
from server.settings import Settings
from tests.go1.conftest import loopback_camera, loopback_health, loopback_settings
from tests.server.harness import TOKEN, Lab, live_server, next_event
from vlmpc_types import Magnitude, Pose, Skill

COURSE, SEED = "indoor-1", 3
START_DISTANCE = 0.85


def crawl_lab() -> Lab:
    crawl = Decision(Skill.CRAWL, Magnitude.SMALL, reasoning="crawl on", raw=["yes Crawl Small"])
    return Lab(script=[crawl])


@pytest.fixture
async def course() -> AsyncIterator[CourseEmulator]:
    async with CourseEmulator(COURSE, SEED, port=0, camera_port=0) as emulator:
        goal = emulator.sim.course.goal
        # head START_DISTANCE before the toy, on the line from the start, facing it
        start = emulator.sim.course.start
        heading = math.atan2(goal.y - start.y, goal.x - start.x)
        head = START_DISTANCE + rm.HEAD_POINT[0]
        await emulator.sim.place(
            Pose(goal.x - head * math.cos(heading), goal.y - head * math.sin(heading), heading)
        )
        yield emulator


def service_settings(tmp: Path, course: CourseEmulator, **values: Any) -> Settings:
    go1 = loopback_settings(course.address[1]).model_dump(mode="json")
    return Settings(
        data_dir=tmp,
        token=TOKEN,
        go1=go1,
        runner={"live_fps": 0.0, "min_query_interval_s": 0.0, **values.pop("runner", {})},
        health=loopback_health(),
        **values,
    )


def walking(cmd: HighCmd) -> bool:
    return cmd.mode == Mode.WALK and (
        abs(cmd.velocity[0]) > 0 or abs(cmd.velocity[1]) > 0 or abs(cmd.yaw_speed) > 0
    )


async def next_proposal(watch: Subscription, within: float = 120) -> GoalProposalEvent:
    """The next goal proposal; an episode that ends first fails the test with its reason."""
    async with asyncio.timeout(within):
        async for event in watch:
            if isinstance(event, GoalProposalEvent):
                return event
            if isinstance(event, EpisodeStateEvent) and event.state not in ("running", "paused"):
                raise AssertionError(f"episode ended before a proposal: {event.reason}")
    raise AssertionError("subscription closed before a proposal")


async def referee(course: CourseEmulator) -> dict[str, Any]:
    async with httpx.AsyncClient(timeout=5) as client:
        verdict: dict[str, Any] = (await client.get(course.referee_url)).json()
    return verdict


async def test_an_emulator_episode_ends_by_the_detector_and_the_referee_agrees(
    tmp_path: Path, course: CourseEmulator
) -> None:
    settings = service_settings(
        tmp_path,
        course,
        runner={"success": "detector"},
        camera=loopback_camera(course.camera_url),
    )
    async with live_server(settings, crawl_lab()) as server:
        episode = await server.create(backend="emulator", method="scripted", budget_s=30)
        ended = await server.wait_ended(episode["id"], within=120)
    assert ended["state"] == "succeeded", ended["end_reason"]
    assert ended["end_reason"].startswith("goal detector: toy")
    assert "(depth)" in ended["end_reason"] or "(memory)" in ended["end_reason"]
    verdict = await referee(course)
    assert verdict["reached"], verdict


async def test_on_go1_the_detector_only_proposes_and_the_operator_decides(
    tmp_path: Path, course: CourseEmulator
) -> None:
    # "detector" is asked for, but a go1 episode ends as a success only by the operator
    settings = service_settings(
        tmp_path,
        course,
        runner={"success": "detector"},
        camera={"kind": "rgbd", "source": course.base_url},
    )
    async with live_server(settings, crawl_lab()) as server:
        bus = server.app_state().bus
        watch = bus.subscribe()
        episode = await server.create(backend="go1", method="scripted", budget_s=30)
        episode_id = episode["id"]
        proposal = await next_proposal(watch)
        assert proposal.distance_m is not None and proposal.distance_m <= 0.4

        # the robot stands still while the proposal waits: no motion command for a second
        await course.emulator.wait_for_command(lambda c: not walking(c), within=2.0)
        with pytest.raises(TimeoutError):
            await course.emulator.wait_for_command(walking, within=1.0)
        pending = (await server.client.get(f"/api/episodes/{episode_id}/goal")).json()
        assert pending["mode"] == "operator" and pending["pending"]["step"] == proposal.step
        assert (await server.get(episode_id))["state"] == "running"

        # an answer moves the robot: no token, no answer
        refused = await server.client.post(
            f"/api/episodes/{episode_id}/goal", json={"reached": True}
        )
        assert refused.status_code == 401
        bad = await server.client.post(
            f"/api/episodes/{episode_id}/goal", json={"reached": "yes"}, headers=server.auth
        )
        assert bad.status_code == 422

        # "not yet": the episode carries on with a decision for that step
        answer = await server.client.post(
            f"/api/episodes/{episode_id}/goal", json={"reached": False}, headers=server.auth
        )
        assert answer.status_code == 200 and answer.json()["state"] == "running"
        answered = await next_event(watch, GoalAnswerEvent, within=10)
        assert answered.reached is False
        decision = await next_event(watch, DecisionEvent, within=30)
        assert decision.step == proposal.step
        # the detector's "reached" never ended it: only a stop does, and it is no success
        stopped = await server.control(episode_id, "stop")
        watch.close()
    assert stopped["state"] == "stopped" and not stopped["success"]


async def test_on_go1_the_operator_confirms_a_proposal_and_the_episode_succeeds(
    tmp_path: Path, course: CourseEmulator
) -> None:
    settings = service_settings(
        tmp_path, course, camera={"kind": "rgbd", "source": course.base_url}
    )
    async with live_server(settings, crawl_lab()) as server:
        watch = server.app_state().bus.subscribe()
        episode = await server.create(backend="go1", method="scripted", budget_s=30)
        await next_proposal(watch)
        confirmed = await server.client.post(
            f"/api/episodes/{episode['id']}/goal", json={"reached": True}, headers=server.auth
        )
        watch.close()
    assert confirmed.status_code == 200, confirmed.text
    ended = confirmed.json()
    assert ended["state"] == "succeeded" and ended["success"]
    assert ended["end_reason"].startswith("operator confirmed the goal (toy")
    assert (await referee(course))["reached"]


async def test_a_stop_wins_over_a_waiting_goal_proposal(
    tmp_path: Path, course: CourseEmulator
) -> None:
    settings = service_settings(
        tmp_path, course, camera={"kind": "rgbd", "source": course.base_url}
    )
    async with live_server(settings, crawl_lab()) as server:
        watch = server.app_state().bus.subscribe()
        episode = await server.create(backend="go1", method="scripted", budget_s=30)
        await next_proposal(watch)
        stopped = await server.control(episode["id"], "stop")
        watch.close()
    assert stopped["state"] == "stopped" and not stopped["success"]


async def test_an_emulator_episode_in_referee_mode_ends_when_the_referee_says_so(
    tmp_path: Path, course: CourseEmulator
) -> None:
    settings = service_settings(
        tmp_path, course, runner={"success": "referee"}, camera=loopback_camera(course.camera_url)
    )
    async with live_server(settings, crawl_lab()) as server:
        episode = await server.create(backend="emulator", method="scripted", budget_s=30)
        ended = await server.wait_ended(episode["id"], within=120)
    assert ended["state"] == "succeeded", ended["end_reason"]
    assert ended["end_reason"] == "goal reached (referee)"
    verdict = await referee(course)
    assert verdict["reached"] and verdict["reached_after_s"] is not None
