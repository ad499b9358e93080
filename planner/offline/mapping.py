"""Putting each frame, and what the body felt, on the local map.

The camera's cells go on the map with the pose (`LocalMap.integrate`); the body's own footprint
is free, since it stands there. Where a forward skill made no progress, what stopped it goes on
the map `felt_ahead` in front of the body: with depth, a walk stopped by nothing the camera saw
was most likely stopped by something low under its view (climbable); a climb, a crawl or a
second failed walk there means a wall. Judged from colour, low things are seen (their run ends
where the floor comes back) but a seat's underside is not: a walk stopped by nothing seen is
felt as an overhang (crawl next), a crawl stopped there as something low (climb next), and
what stops a climb too as a wall.
"""

from __future__ import annotations

import math

from planner.offline.localmap import LocalMap
from planner.offline.memory import Memory
from planner.offline.perception import CellKind, CellLabels
from planner.offline.progress import StepOutcome
from planner.offline.rollout import PASSES
from planner.offline.settings import OfflineSettings
from vlmpc_types import Skill


def update_map(
    memory: Memory,
    labels: CellLabels,
    outcome: StepOutcome,
    settings: OfflineSettings,
    from_colour: bool = False,
) -> None:
    """Put this frame in the map; where a move made no progress, put what the body felt
    (`from_colour`: judged without depth, where an overhang is the likelier thing unseen)."""
    if memory.local_map is None:
        memory.local_map = LocalMap(settings, memory.x, memory.y)
    local_map = memory.local_map
    local_map.stand(memory.x, memory.y)
    local_map.integrate(memory.x, memory.y, memory.yaw, labels)
    skill = outcome.skill
    if outcome.progress is not False or skill is None or skill not in PASSES:
        return
    sign = -1.0 if skill is Skill.BACKWARD else 1.0
    fx = memory.x + sign * settings.felt_ahead * math.cos(memory.yaw)
    fy = memory.y + sign * settings.felt_ahead * math.sin(memory.yaw)
    felt = local_map.kind_at(fx, fy)
    kind = CellKind.BLOCKED
    if from_colour:
        if skill is Skill.WALK and felt not in (CellKind.CRAWL, CellKind.CLIMB, CellKind.BLOCKED):
            kind = CellKind.CRAWL
        elif skill is Skill.CRAWL and felt is CellKind.CRAWL:
            kind = CellKind.CLIMB
    elif skill is Skill.WALK and felt not in (CellKind.CLIMB, CellKind.BLOCKED):
        kind = CellKind.CLIMB
    local_map.set_disc(fx, fy, settings.felt_radius, kind)
