"""The offline planner's local map: path costs match a plain Dijkstra, obstacles stay in memory
once out of view, a felt failure goes on the map, and the map reads only the observation."""

from __future__ import annotations

import heapq
import math

import numpy as np

from planner.offline import OfflinePlanner, OfflineSettings
from planner.offline.localmap import LocalMap, _relax
from planner.offline.memory import Memory
from planner.offline.navigate import Navigator
from planner.offline.perception import CellKind, CellLabels
from planner.skills import load_skill_table
from tests.offline import synthetic as syn
from vlmpc_types import Magnitude, Pose, Skill


def _dijkstra(to_go: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """Reference: to_go[i] = min(to_go[i], step * cost[i] + to_go[j]) over 8 neighbours."""
    n = to_go.shape[0]
    best = to_go.astype(np.float64).copy()
    queue = [(best[i, j], i, j) for i in range(n) for j in range(n) if np.isfinite(best[i, j])]
    heapq.heapify(queue)
    while queue:
        value, i, j = heapq.heappop(queue)
        if value > best[i, j]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = i + di, j + dj
                if (di or dj) and 0 <= a < n and 0 <= b < n:
                    candidate = value + cost[a, b] * (math.sqrt(2.0) if di and dj else 1.0)
                    if candidate < best[a, b]:
                        best[a, b] = candidate
                        heapq.heappush(queue, (candidate, a, b))
    return best


def test_path_costs_match_dijkstra_round_walls() -> None:
    rng = np.random.default_rng(3)
    n = 40
    cost = rng.uniform(1.0, 2.0, (n, n)).astype(np.float32)
    cost[10, 5:35] = 2e3  # a long wall and an L-shaped one: paths must bend round them
    cost[25:38, 20] = 2e3
    cost[25, 8:21] = 2e3
    to_go = np.full((n, n), np.inf, dtype=np.float32)
    to_go[0, :] = np.arange(n, dtype=np.float32) * 0.1
    fast = _relax(to_go, cost)
    reference = _dijkstra(to_go, cost)
    reachable = reference < 1.5e3
    assert np.array_equal(np.isfinite(fast), reachable)
    assert np.abs(fast[reachable] - reference[reachable]).max() < 0.05


def test_a_wall_seen_once_stays_on_the_map_after_turning_away() -> None:
    planner = OfflinePlanner()
    first = planner.decide_sync(syn.observation([syn.wall(0.9)], pose=Pose(0, 0, 0)))
    assert first.skill in (Skill.LEFT, Skill.RIGHT)
    yaw = 1.35 if first.skill is Skill.LEFT else -1.35
    planner.decide_sync(syn.observation([], pose=Pose(0, 0, yaw), step=1))
    local_map = planner._state.memory.local_map
    assert local_map is not None and local_map.frames == 2
    assert local_map.kind_at(1.17, 0.0) is CellKind.BLOCKED
    assert local_map.kind_at(0.8, 0.0) is CellKind.FREE


def test_a_walk_that_made_no_progress_puts_a_climbable_obstacle_ahead() -> None:
    planner = OfflinePlanner()
    frame = syn.observation([], pose=Pose(0, 0, 0))
    assert planner.decide_sync(frame).skill is Skill.WALK
    planner.decide_sync(syn.observation([], pose=Pose(0, 0, 0), step=1))
    local_map = planner._state.memory.local_map
    assert local_map is not None
    assert local_map.kind_at(0.45, 0.0) is CellKind.CLIMB


def test_floor_seen_again_and_again_clears_a_stray_obstacle() -> None:
    settings = OfflineSettings()
    local_map = LocalMap(settings, 0.0, 0.0)
    one = np.array([1.0], dtype=np.float32)
    zero = np.array([0.0], dtype=np.float32)
    local_map.integrate(0, 0, 0, CellLabels(one, zero, np.array([CellKind.BLOCKED], np.uint8)))
    ahead = 1.0 + settings.camera_forward
    assert local_map.kind_at(ahead, 0.0) is CellKind.BLOCKED
    floor = CellLabels(one, zero, np.array([CellKind.FREE], np.uint8))
    local_map.integrate(0, 0, 0, floor)
    assert local_map.kind_at(ahead, 0.0) is CellKind.BLOCKED
    for _ in range(3):
        local_map.integrate(0, 0, 0, floor)
    assert local_map.kind_at(ahead, 0.0) is CellKind.FREE


def test_no_straight_move_is_offered_that_ends_further_from_the_toy() -> None:
    """Facing a wall with the toy behind: walking up to the wall only adds path, so every
    option offered turns first (or backs off)."""
    settings = OfflineSettings()
    local_map = LocalMap(settings, 0.0, 0.0)
    for y in np.arange(-1.5, 1.51, 0.1):
        local_map.set_disc(1.4, float(y), 0.1, CellKind.BLOCKED)
    goal = (-1.0, 0.0)
    field = local_map.cost_to_go(0.0, 0.0, goal, (0.0, 0.0, 0.0))
    navigator = Navigator(settings, load_skill_table("paper"))
    here = field.at(0.0, 0.0)
    walk = navigator.rollout.score(field, (0.0, 0.0, 0.0), Skill.WALK, Magnitude.SMALL, goal, 0.0)
    assert walk is not None and walk.left > here  # the walk alone would be offered
    options = navigator.options(field, (0.0, 0.0, 0.0), goal, None, None)
    assert options
    assert all(o.skill is not Skill.WALK for o in options)


def _logs_ahead(settings: OfflineSettings) -> LocalMap:
    """Three logs across the way, the first 0.7 m ahead (outdoor-1 after the bushes)."""
    local_map = LocalMap(settings, 0.0, 0.0)
    for x in (0.7, 1.3, 1.9):
        for y in np.arange(-2.5, 2.51, 0.05):
            local_map.set_disc(x, float(y), 0.05, CellKind.CLIMB)
    return local_map


def test_logs_ahead_are_climbed_at_once_not_walked_up_to_first() -> None:
    """With the toy beyond the logs, walking up to the first log only spends a Walk before the
    same Climb; the path estimate prices the steps still to cross (`climb_cost`) so the climb
    now scores best. At the old price (1.5) the walk up to the log looked cheapest."""
    goal = (2.6, 0.8)
    for climb_cost, first in ((3.0, Skill.CLIMB), (1.5, Skill.WALK)):
        settings = OfflineSettings(climb_cost=climb_cost)
        field = _logs_ahead(settings).cost_to_go(0.0, 0.0, goal, (0.0, 0.0, 0.0))
        navigator = Navigator(settings, load_skill_table("paper"))
        options = navigator.options(field, (0.0, 0.0, 0.0), goal, None, None)
        assert options[0].skill is first, (climb_cost, options[:3])
    assert OfflineSettings().climb_cost == 3.0


def test_a_turn_made_before_the_toy_was_seen_does_not_bind_the_next_move() -> None:
    """The walk a turn was chosen for is kept while the target is the same; once the toy has
    come into view (or its believed place has moved) the move is chosen afresh."""
    settings = OfflineSettings()
    navigator = Navigator(settings, load_skill_table("paper"))
    memory = Memory()
    memory.commit, memory.commit_goal, memory.goal_xy = (Skill.WALK, Magnitude.SMALL), None, None
    assert not navigator.target_changed(memory)
    memory.goal_xy = (2.0, 1.0)  # the toy came into view after the turn
    assert navigator.target_changed(memory)
    memory.commit_goal = (2.1, 1.1)
    assert not navigator.target_changed(memory)
    memory.commit_goal = (3.0, 1.0)  # its place was misjudged by a metre
    assert navigator.target_changed(memory)
