"""The offline planner without depth (`offline-rgb`): heights from colour runs on a flat floor,
hue edges that leave a slope's height unknown, floor colours learned by walking, and what a
failed climb means when the view came from colour."""

from __future__ import annotations

import numpy as np

from planner.offline import OfflinePlanner, OfflineSettings
from planner.offline.colour_scene import ColourPerception, FloorColours
from planner.offline.floor import floor_depth
from planner.offline.mapping import update_map
from planner.offline.memory import Memory
from planner.offline.perception import CellKind, CellLabels, ObstacleKind, Scene, camera_model
from planner.offline.progress import StepOutcome
from tests.offline import synthetic as syn
from vlmpc_types import Magnitude, Pose, Skill

NO_DEPTH = OfflineSettings(use_depth=False)
FIRST = StepOutcome(None, None, None, None, None, None)
GREEN = (40, 140, 40)
BROWN = (140, 110, 80)


def _judge(boxes: list[syn.Box]) -> Scene:
    camera = syn.intrinsics()
    rgb, _ = syn.render(boxes, camera)
    return ColourPerception(NO_DEPTH).judge(rgb, camera, FloorColours(), (0, 0, 0), FIRST)


def test_colour_is_the_default_without_depth() -> None:
    assert NO_DEPTH.floor_from_colour
    planner = OfflinePlanner(NO_DEPTH)
    decision = planner.decide_sync(syn.observation([syn.wall(0.9)], pose=Pose(0, 0, 0)))
    assert "judged from their colour" in decision.raw[0]


def test_a_low_step_is_climbable_and_a_wall_blocked_without_depth() -> None:
    step = _judge([syn.step(1.0, 0.08)]).ahead
    assert step.kind is ObstacleKind.CLIMBABLE
    assert abs(step.distance - 1.0) < 0.15
    assert step.top < NO_DEPTH.colour_climbable_height
    tall = _judge([syn.step(1.0, 0.5)]).ahead
    assert tall.kind is ObstacleKind.BLOCKED
    wall = _judge([syn.wall(1.2)]).ahead
    assert wall.kind is ObstacleKind.BLOCKED
    assert abs(wall.distance - 1.2) < 0.15


def test_the_planner_climbs_a_log_it_sees_only_in_colour() -> None:
    planner = OfflinePlanner(NO_DEPTH)
    observation = syn.observation([syn.step(0.8, 0.1, length=0.15)], pose=Pose(0, 0, 0))
    decision = planner.decide_sync(observation)
    assert "climbable" in decision.raw[0]
    assert decision.skill is Skill.CLIMB and decision.magnitude is Magnitude.SMALL


def test_a_slope_ending_in_another_hue_below_the_horizon_is_of_unknown_height() -> None:
    """Brown ground rising 0.25 m with a green hedge behind: the brown run's top could be a
    hill's crest, so no face is placed; with a grey wall behind, the brown run ends where the
    grey begins and is a face where it stands."""
    settings = OfflineSettings()
    camera = syn.intrinsics()
    model = camera_model(camera, (camera.height_px, camera.width), settings)
    mound = syn.step(1.5, 0.25, length=0.8)
    centre = camera.width // 2
    for behind, placed in ((syn.Box(2.3, 2.5, -2, 2, 0, 1, GREEN), False), (syn.wall(2.3), True)):
        rgb, depth = syn.render([mound, behind], camera)
        judged = floor_depth(rgb, model, settings)
        rows = np.flatnonzero(np.all(rgb[:, centre] == mound.rgb, axis=1))
        assert rows.size > 5
        assert bool(np.all(judged[rows, centre] > 0)) is placed
        if placed:  # the face where it stands (its top surface, seen behind, is not a face)
            front = rows[depth[rows, centre] < depth[rows, centre].min() + 0.1]
            assert np.allclose(judged[front, centre], depth[front, centre], atol=0.1)


def test_a_hedge_behind_a_bench_seat_is_a_wall_without_depth() -> None:
    """A bench seat at the camera's height in front of a hedge caps the hedge's run with
    another hue below the horizon, which alone would leave the hedge of unknown height (a
    dead end read as open). The seat is a thin band with the hedge's own hue above it, so the
    hedge goes on behind it: a wall where it stands (`colour_seat_rows`); off, it is unseen."""
    hedge = syn.Box(1.6, 2.1, -2.0, 2.0, 0.0, 0.9, GREEN)
    seat = syn.Box(1.2, 1.6, -1.0, 1.0, 0.28, 0.33)
    seen = _judge([hedge, seat]).ahead
    assert seen.kind is ObstacleKind.BLOCKED, seen
    assert abs(seen.distance - 1.6) < 0.15
    camera = syn.intrinsics()
    rgb = syn.render([hedge, seat], camera)[0]
    off = OfflineSettings(use_depth=False, colour_seat_rows=0)
    unseen = ColourPerception(off).judge(rgb, camera, FloorColours(), (0, 0, 0), FIRST).ahead
    assert unseen.kind is ObstacleKind.NONE, unseen


def test_a_cushion_against_a_grey_wall_is_climbable_without_depth() -> None:
    """No floor shows between a 12 cm cushion and the white wall right behind it: the run of
    other colours would reach the top of the image and read as a wall at the cushion. A tinted
    run ending in grey ends there (`colour_edge_grey`, `colour_edge_tint`): the cushion is low,
    the wall above meets no floor and is left out."""
    cushion = syn.step(1.0, 0.12, length=0.3)
    ahead = _judge([cushion, syn.wall(1.3)]).ahead
    assert ahead.kind is ObstacleKind.CLIMBABLE, ahead
    assert abs(ahead.distance - 1.0) < 0.15
    grey = OfflineSettings(use_depth=False, colour_edge_tint=255)  # no grey/tinted edges
    camera = syn.intrinsics()
    scene = ColourPerception(grey).judge(
        syn.render([cushion, syn.wall(1.3)], camera)[0], camera, FloorColours(), (0, 0, 0), FIRST
    )
    assert scene.ahead.kind is ObstacleKind.BLOCKED  # what it read before


def test_floor_colours_are_learned_only_once_walked_over() -> None:
    strip = np.zeros(8, dtype=np.bool_)
    strip[3] = True
    start = np.zeros(8, dtype=np.bool_)
    start[5] = True
    colours = FloorColours()
    colours.wait(start, (0.0, 0.0, 0.0))
    assert colours.known is not None and colours.known[5], "the start's floor is floor"
    colours.wait(strip, (0.0, 0.0, 0.0))
    colours.learn((0.0, 0.0, 0.5), walked=False, distance=0.7)
    assert not colours.known[3], "a turn walks over nothing"
    colours.learn((0.3, 0.0, 0.0), walked=True, distance=0.7)
    assert not colours.known[3], "a short walk did not reach the strip"
    copied = colours.copy()
    copied.learn((1.2, 0.0, 0.0), walked=True, distance=0.7)
    assert copied.known is not None and copied.known[3]
    assert not colours.known[3], "a copy learns on its own"
    colours.learn((0.0, 1.2, 0.0), walked=True, distance=0.7)
    assert not colours.known[3], "walked sideways of the strip, not over it"


def test_from_colour_a_stopped_walk_is_felt_as_an_overhang_then_as_something_low() -> None:
    """Without depth a seat's underside is not seen, so a walk stopped where the view was clear
    is felt as an overhang (crawl next), a crawl stopped there as something low (climb next),
    and a climb stopped there too as a wall. With depth the low thing comes first."""
    empty = CellLabels(np.zeros(0, np.float32), np.zeros(0, np.float32), np.zeros(0, np.uint8))

    def felt(from_colour: bool, *skills: Skill) -> CellKind:
        memory = Memory()
        for skill in skills:
            outcome = StepOutcome(skill, Magnitude.SMALL, 0.0, 0.0, 0.0, False)
            update_map(memory, empty, outcome, NO_DEPTH, from_colour)
        assert memory.local_map is not None
        return memory.local_map.kind_at(NO_DEPTH.felt_ahead, 0.0)

    walk, crawl, climb = Skill.WALK, Skill.CRAWL, Skill.CLIMB
    assert felt(True, walk) is CellKind.CRAWL
    assert felt(True, walk, crawl) is CellKind.CLIMB
    assert felt(True, walk, crawl, climb) is CellKind.BLOCKED
    assert felt(False, walk) is CellKind.CLIMB
    assert felt(False, walk, climb) is CellKind.BLOCKED


def test_a_round_bush_stands_where_its_front_meets_the_floor_without_depth() -> None:
    """A bush's leaves bulge: beside its front its sides stand over the ground (here a green
    box 0.15 m up, 0.8 m wide, around a 0.4 m wide one on the floor), so a column there meets
    the floor far behind the bush's front (1.9 m for 1.0 m). Foliage stands at the nearest
    foot of a face on its row (`colour_foliage_columns`); a brown thing of that shape, or the
    bush with the setting off, is read column by column."""
    camera = syn.intrinsics()
    model = camera_model(camera, (camera.height_px, camera.width), NO_DEPTH)
    side = round(camera.cx - camera.fx * 0.24)  # 0.24 m left of the middle, at 1 m
    for rgb, setting, at_front in (
        (GREEN, NO_DEPTH, True),
        (GREEN, OfflineSettings(use_depth=False, colour_foliage_columns=0), False),
        (BROWN, NO_DEPTH, False),
    ):
        front = syn.Box(1.0, 1.4, -0.2, 0.2, 0.0, 0.8, rgb)
        sides = syn.Box(1.0, 1.4, -0.4, 0.4, 0.15, 0.8, rgb)
        image, depth = syn.render([front, sides], camera)
        judged = floor_depth(image, model, setting)
        rows = np.flatnonzero(np.all(image[:, side] == rgb, axis=1))
        rows = rows[depth[rows, side] < 1.1]  # the side's front face, below the horizon
        assert rows.size > 5
        placed = judged[rows, side]
        assert bool(np.all(np.abs(placed - depth[rows, side]) < 0.1)) is at_front, placed
        if not at_front:
            assert float(np.median(placed)) > 1.5
