"""The goal detector watches while the robot moves: a Walk Large toward a toy 3 m ahead on an
open lawn (`data/lawn.toml`) is cut short within the success radius, instead of carrying the
head 4.2 m, over the toy, and searching for it afterwards.

- sim: the sim shows the detector its head camera every 0.1 s of sim time during the skill;
- emulator: the real path (Go1 driver over UDP, RGB-D camera over HTTP, the course emulator),
  where the runner polls the camera beside the skill and cancels it on "reached"; the
  emulator's referee, which the planner never sees, agrees the toy was reached.
Both with `success = "detector"`, the only judge a real robot has.
"""

from __future__ import annotations

import math
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from planner.base import Decision
from robot_driver.go1.course_emulator import CourseEmulator
from robot_driver.sim import robot_model as rm
from server.courses import with_course_files
from server.settings import Settings
from tests.go1.conftest import loopback_settings
from tests.server.harness import TOKEN, Lab, live_server
from vlmpc_types import Magnitude, Skill

LAWN = Path(__file__).parent / "data" / "lawn.toml"
GOAL = (3.0, 0.0)
RADIUS = 0.4
WALK_LARGE_S = 7.0


def walk_lab() -> Lab:
    walk = Decision(Skill.WALK, Magnitude.LARGE, reasoning="walk on", raw=["Walk Large"])
    return Lab(script=[walk])


def head_distance(pose: dict[str, Any]) -> float:
    head_x = pose["x"] + rm.HEAD_POINT[0] * math.cos(pose["yaw"])
    head_y = pose["y"] + rm.HEAD_POINT[0] * math.sin(pose["yaw"])
    return math.hypot(head_x - GOAL[0], head_y - GOAL[1])


def assert_cut_short(ended: dict[str, Any]) -> dict[str, Any]:
    assert ended["state"] == "succeeded", ended["end_reason"]
    assert ended["end_reason"].startswith("goal detector: toy")
    assert ended["end_reason"].endswith("seen during Walk Large")
    (step,) = ended["steps"]
    assert step["skill"] == "Walk" and step["magnitude"] == "Large" and step["stopped"]
    # walking the 2.3 m to the radius at 0.6 m/s takes 3.9 s; the whole skill is 7 s
    assert 3.0 < step["skill_seconds"] < 5.5, step["skill_seconds"]
    return dict(step)


async def test_on_sim_a_walk_large_stops_at_the_toy(tmp_path: Path) -> None:
    settings = with_course_files(
        Settings(
            data_dir=tmp_path,
            token=TOKEN,
            runner={"success": "detector", "live_fps": 0.0, "min_query_interval_s": 0.0},
        ),
        [LAWN],
    )
    async with live_server(settings, walk_lab()) as server:
        episode = await server.create(
            backend="sim", course="lawn", method="scripted", budget_s=30, seed=0
        )
        ended = await server.wait_ended(episode["id"], within=60)
    step = assert_cut_short(ended)
    # the referee's truth: the head stopped inside the radius, short of the toy
    assert head_distance(step["pose_after"]) <= RADIUS
    assert step["pose_after"]["x"] + rm.HEAD_POINT[0] < GOAL[0]


@pytest.fixture
async def lawn() -> AsyncIterator[CourseEmulator]:
    async with CourseEmulator(str(LAWN), 0, port=0, camera_port=0) as emulator:
        yield emulator


async def test_on_the_go1_emulator_a_walk_large_stops_at_the_toy(
    tmp_path: Path, lawn: CourseEmulator
) -> None:
    settings = Settings(
        data_dir=tmp_path,
        token=TOKEN,
        go1=loopback_settings(lawn.address[1]).model_dump(mode="json"),
        runner={"success": "detector", "live_fps": 0.0, "min_query_interval_s": 0.0},
        camera={"emulator_url": lawn.camera_url},
    )
    async with live_server(settings, walk_lab()) as server:
        episode = await server.create(backend="emulator", method="scripted", budget_s=30)
        ended = await server.wait_ended(episode["id"], within=60)
    assert_cut_short(ended)
    async with httpx.AsyncClient(timeout=5) as client:
        verdict = (await client.get(lawn.referee_url)).json()
    assert verdict["reached"], verdict
