"""The mechanisms that carry the offline planner onto courses it was not tuned on (issue 13):
gaps measured on the fine map, loops without motion and the recovery ladder, a sense of where
the toy can be, a red thing that is not the toy, and free floor from colour without depth."""

from __future__ import annotations

import math

import numpy as np

from planner.offline import OfflinePlanner, OfflineSettings
from planner.offline.floor import floor_depth
from planner.offline.localmap import LocalMap
from planner.offline.memory import Memory
from planner.offline.perception import CellLabels, camera_model
from planner.offline.search import should_search
from tests.offline import synthetic as syn
from vlmpc_types import Magnitude, Pose, Skill


def _post(local_map: LocalMap, x: float, y: float) -> None:
    """A stool leg (4 cm) at (x, y), seen twice."""
    labels = CellLabels(
        np.array([x - 0.265], np.float32), np.array([y], np.float32), np.array([4], np.uint8)
    )
    for _ in range(2):
        local_map.integrate(0.0, 0.0, 0.0, labels)


def _free_between(local_map: LocalMap, gap: float) -> bool:
    """Is there a path through a gap of `gap` metres between two rows of legs at x = 2?"""
    half = local_map.s.plan_window * local_map.s.map_cell / 2 + 0.2  # past the window's sides
    for y in (np.arange(-round(half / 0.05), round(half / 0.05)) + 0.5) * 0.05:  # every 5 cm
        if abs(y) > gap / 2:
            _post(local_map, 2.0, float(y))
    field = local_map.cost_to_go(0.0, 0.0, (2.9, 0.0), (0.0, 0.0, 0.0))  # in the window
    return math.isfinite(field.at(0.0, 0.0))


def test_a_half_metre_gap_stays_open_on_the_fine_map_and_a_narrow_one_closes() -> None:
    settings = OfflineSettings()
    assert _free_between(LocalMap(settings, 0.0, 0.0), 0.5)
    assert not _free_between(LocalMap(settings, 0.0, 0.0), 0.3)
    coarse = OfflineSettings(map_subcells=1)  # the old 10 cm cells closed the 0.5 m gap
    assert not _free_between(LocalMap(coarse, 0.0, 0.0), 0.5)


def test_a_loop_without_motion_climbs_the_recovery_ladder() -> None:
    """Crawled in, then nothing moves the body: back off, then the crawl that brought it in."""
    planner = OfflinePlanner()
    frame = syn.observation([syn.overhang(0.5, underside=0.28)], pose=Pose(0, 0, 0))
    first = planner.decide_sync(frame)
    assert first.skill is Skill.CRAWL
    texts, skills = [], []
    for step in range(1, 12):
        pose = Pose(0.6, 0.0, 0.0)  # one crawl moved the body, then nothing does
        observation = syn.observation([syn.wall(0.4)], pose=pose, step=step)
        decision = planner.decide_sync(observation)
        texts.append(decision.raw[0])
        skills.append(decision.skill)
    looped = [i for i, text in enumerate(texts) if "a loop without motion" in text]
    assert looped, texts
    i = looped[0]
    assert skills[i] is Skill.BACKWARD
    assert skills[i + 1] is Skill.CRAWL, skills
    assert "recovery" in texts[i + 1]


def test_far_from_everything_mapped_it_searches_near_the_course() -> None:
    settings = OfflineSettings()
    memory = Memory(start_yaw=0.0)
    memory.local_map = LocalMap(settings, 0.0, 0.0)
    labels = CellLabels(
        np.array([1.5], np.float32), np.array([0.0], np.float32), np.array([4], np.uint8)
    )
    for _ in range(2):
        memory.local_map.integrate(0.0, 0.0, 0.0, labels)  # one obstacle 1.8 m ahead
    memory.x = 3.0
    assert should_search(memory, settings) is None  # still near it
    memory.x = 6.0
    assert should_search(memory, settings) is not None  # walked off the course
    memory.x = 12.0
    why = should_search(memory, settings)
    assert why is not None and "start direction" in why


def test_red_up_on_a_seat_is_not_the_toy() -> None:
    seat = syn.Box(1.2, 1.6, -0.3, 0.3, 0.4, 0.5, syn.RED)
    decision = OfflinePlanner().decide_sync(syn.observation([seat], pose=Pose(0, 0, 0)))
    assert "red chew toy is not in view" in decision.raw[0]
    toy = OfflinePlanner().decide_sync(syn.observation([syn.toy(1.5)], pose=Pose(0, 0, 0)))
    assert "red chew toy is visible" in toy.raw[0]


def test_free_floor_from_colour_finds_the_wall_without_depth() -> None:
    settings = OfflineSettings()
    camera = syn.intrinsics()
    rgb, depth = syn.render([syn.wall(1.5)], camera)
    model = camera_model(camera, rgb.shape[:2], settings)
    judged = floor_depth(rgb, model, settings)
    column = judged[:, rgb.shape[1] // 2]
    truth = depth[:, rgb.shape[1] // 2]
    face = (truth > 0) & (np.abs(truth - truth[truth > 0].min()) < 0.3)
    rows = np.flatnonzero(face & (column > 0))
    assert rows.size, "no face found where the wall stands"
    assert np.allclose(column[rows], truth[rows], atol=0.15)
    planner = OfflinePlanner(OfflineSettings(use_depth=False, floor_from_colour=True))
    decision = planner.decide_sync(syn.observation([syn.wall(0.9)], pose=Pose(0, 0, 0)))
    assert "judged from their colour" in decision.raw[0]
    assert decision.skill in (Skill.LEFT, Skill.RIGHT)
    assert decision.magnitude in Magnitude
