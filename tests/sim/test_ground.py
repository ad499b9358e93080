"""Rugs and light: a rug is floor the robot walks over; the sun is the course's, drawn per trial
from its `[random]`, and the defaults are the light every course had before."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner.skills import SkillTable
from robot_driver.sim import SimRobot
from robot_driver.sim.course import CourseError, load_course, parse_course
from robot_driver.sim.light import AZIMUTH_DEG, Light
from vlmpc_types import Magnitude, Skill

LAWN = """
name = "rug-lawn"
setting = "indoor"
bounds = [-1.0, 5.0, -2.0, 2.0]
[goal]
x = 4.5
y = 1.5
"""
RUG = """
[[obstacles]]
kind = "rug"
x = 1.2
y = 0.0
size = [1.4, 1.2, 0.02]
pattern = "stripes"
"""
SUN = """
[light]
azimuth_deg = 90
elevation_deg = 30
intensity = 0.5
[random]
light_azimuth_deg = 90
light_elevation_deg = 15
light_intensity = 0.4
"""


def write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace('"rug-lawn"', f'"{name}"'), encoding="utf-8")
    return str(path)


async def walked(course: str, table: SkillTable) -> float:
    async with SimRobot(course, seed=0) as robot:
        result = await robot.execute(table.command(Skill.WALK, Magnitude.MEDIUM))
    assert result.pose_after is not None and result.pose_before is not None
    return result.pose_after.x - result.pose_before.x


async def test_the_robot_walks_over_a_rug_as_over_the_floor(
    tmp_path: Path, table: SkillTable
) -> None:
    bare = await walked(write(tmp_path, "bare", LAWN), table)
    over = await walked(write(tmp_path, "rugged", LAWN + RUG), table)
    assert bare > 0.5
    assert abs(over - bare) < 0.05, (over, bare)


def test_a_thick_rug_is_refused_naming_the_field() -> None:
    with pytest.raises(CourseError, match=r"obstacles\.0\.size\.2: a rug is flat"):
        parse_course(LAWN + RUG.replace("0.02]", "0.05]"))
    with pytest.raises(CourseError, match=r"obstacles\.0\.pattern"):
        parse_course(LAWN + RUG.replace('"stripes"', '"paisley"'))


def test_the_sun_is_drawn_per_trial_within_its_limits(tmp_path: Path) -> None:
    path = write(tmp_path, "sunny", LAWN + SUN)
    nominal = load_course(path).light
    assert nominal == Light(90.0, 30.0, 0.5)
    lights = [load_course(path, seed=seed).light for seed in range(20)]
    assert lights == [load_course(path, seed=seed).light for seed in range(20)]
    assert len({light.azimuth_deg for light in lights}) == 20
    assert all(0 <= light.azimuth_deg <= 180 for light in lights)
    assert all(15 <= light.elevation_deg <= 45 for light in lights)
    assert all(0.2 <= light.intensity <= 0.9 for light in lights)
    # no [light] and no ranges: every trial has the sun courses always had
    plain = load_course(write(tmp_path, "plain", LAWN), seed=3).light
    assert plain.azimuth_deg == AZIMUTH_DEG and plain.intensity == 1.0


def test_the_sun_is_not_an_obstacles_to_draw() -> None:
    with pytest.raises(CourseError, match=r"obstacles\.0\.random\.light_intensity"):
        parse_course(LAWN + RUG + "random = { light_intensity = 0.2 }\n")


async def test_a_dimmer_sun_darkens_the_head_view(tmp_path: Path) -> None:
    frames = []
    for intensity in (1.0, 0.4):
        text = LAWN + SUN.replace("intensity = 0.5", f"intensity = {intensity}")
        text = text.replace("light_intensity = 0.4", "light_intensity = 0.0")
        async with SimRobot(write(tmp_path, f"sun-{int(intensity * 10)}", text), seed=0) as robot:
            frames.append((await robot.observe()).rgb.astype(np.float64))
    bright, dim = (frame[120:].mean() for frame in frames)
    assert dim < 0.75 * bright, (dim, bright)
