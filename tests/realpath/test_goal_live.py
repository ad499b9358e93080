"""The goal detector watches while the robot moves: a Walk Large toward a toy 2 m (and 3 m) ahead
on an open lawn (`data/lawn-2m.toml`, `data/lawn.toml`) is cut short within the success radius,
instead of carrying the head 4.2 m, over the toy, and searching for it afterwards.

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
from tests.go1.conftest import loopback_camera, loopback_health, loopback_settings
from tests.server.harness import TOKEN, Lab, live_server
from vlmpc_types import Magnitude, Skill

DATA = Path(__file__).parent / "data"
#: course name -> the toy's distance straight ahead of the start
LAWNS = {"lawn-2m": 2.0, "lawn": 3.0}
RADIUS = 0.4
WALK_SPEED = 0.6  # Walk Large: 0.6 m/s for 7 s, 4.2 m


def walk_lab() -> Lab:
    walk = Decision(Skill.WALK, Magnitude.LARGE, reasoning="walk on", raw=["Walk Large"])
    return Lab(script=[walk])


def head_distance(pose: dict[str, Any], goal_x: float) -> float:
    head_x = pose["x"] + rm.HEAD_POINT[0] * math.cos(pose["yaw"])
    head_y = pose["y"] + rm.HEAD_POINT[0] * math.sin(pose["yaw"])
    return math.hypot(head_x - goal_x, head_y)


def assert_cut_short(ended: dict[str, Any], goal_x: float) -> dict[str, Any]:
    assert ended["state"] == "succeeded", ended["end_reason"]
    assert ended["end_reason"].startswith("goal detector: toy")
    assert ended["end_reason"].endswith("seen during Walk Large")
    (step,) = ended["steps"]
    assert step["skill"] == "Walk" and step["magnitude"] == "Large" and step["stopped"]
    assert step["goal_seen"]
    # the head walks to the radius (3.9 s for the toy 3 m ahead, 2.2 s for 2 m) of a 7 s skill
    to_radius_s = (goal_x - RADIUS - rm.HEAD_POINT[0]) / WALK_SPEED
    assert to_radius_s - 0.9 < step["skill_seconds"] < to_radius_s + 1.6, step["skill_seconds"]
    return dict(step)


@pytest.mark.parametrize("course", LAWNS)
async def test_on_sim_a_walk_large_stops_at_the_toy(tmp_path: Path, course: str) -> None:
    goal_x = LAWNS[course]
    settings = with_course_files(
        Settings(
            data_dir=tmp_path,
            token=TOKEN,
            runner={"success": "detector", "live_fps": 0.0, "min_query_interval_s": 0.0},
        ),
        [DATA / f"{course}.toml"],
    )
    async with live_server(settings, walk_lab()) as server:
        episode = await server.create(
            backend="sim", course=course, method="scripted", budget_s=30, seed=0
        )
        ended = await server.wait_ended(episode["id"], within=60)
    step = assert_cut_short(ended, goal_x)
    # the referee's truth: the head stopped inside the radius, short of the toy
    assert head_distance(step["pose_after"], goal_x) <= RADIUS
    assert step["pose_after"]["x"] + rm.HEAD_POINT[0] < goal_x


@pytest.fixture
async def lawn() -> AsyncIterator[CourseEmulator]:
    async with CourseEmulator(str(DATA / "lawn-2m.toml"), 0, port=0, camera_port=0) as emulator:
        yield emulator


async def test_on_the_go1_emulator_a_walk_large_stops_at_the_toy(
    tmp_path: Path, lawn: CourseEmulator
) -> None:
    settings = Settings(
        data_dir=tmp_path,
        token=TOKEN,
        go1=loopback_settings(lawn.address[1]).model_dump(mode="json"),
        runner={"success": "detector", "live_fps": 0.0, "min_query_interval_s": 0.0},
        camera=loopback_camera(lawn.camera_url),
        health=loopback_health(),
    )
    async with live_server(settings, walk_lab()) as server:
        episode = await server.create(backend="emulator", method="scripted", budget_s=30)
        ended = await server.wait_ended(episode["id"], within=60)
    assert_cut_short(ended, LAWNS["lawn-2m"])
    async with httpx.AsyncClient(timeout=5) as client:
        verdict = (await client.get(lawn.referee_url)).json()
    assert verdict["reached"], verdict
