"""Choosing the next skill on the local map: a look-ahead over the skills the robot has.

Turns and moves come in fixed sizes (the skill table), so rather than steering toward a path the
navigator tries each skill it could send — Walk, Climb and Crawl straight on, Backward, and each
turn followed by the best move from the new heading — on the map (`rollout.py` runs and scores
each move). The cheapest wins; reaching the toy with the head ends the sum early. When the toy
was seen its position is the target, else progress along the starting direction (`search.py`
once the body has left the course).
"""

from __future__ import annotations

import math

import numpy as np

from planner.offline import search
from planner.offline.choice import Choice
from planner.offline.localmap import CostField, LocalMap
from planner.offline.memory import Memory, PlanStep
from planner.offline.perception import CellKind
from planner.offline.rollout import Option, Rollout
from planner.offline.settings import OfflineSettings
from planner.skills import SkillTable
from vlmpc_types import Magnitude, Skill

S, M, L = Magnitude.SMALL, Magnitude.MEDIUM, Magnitude.LARGE


class Navigator:
    """Scores the skill table's skills on a `CostField` and picks one."""

    def __init__(self, settings: OfflineSettings, table: SkillTable) -> None:
        self.s = settings
        self.rollout = Rollout(settings, table)

    def options(
        self,
        field: CostField,
        pose: tuple[float, float, float],
        goal: tuple[float, float] | None,
        last_turn: Skill | None,
        banned: Skill | None,
        under: bool = False,
    ) -> list[Option]:
        """Every candidate, scored; cheapest first. `under` an overhang the body cannot turn
        (the turns stand it up), so only straight moves are tried."""
        moves = [(Skill.WALK, S), (Skill.WALK, M), (Skill.CLIMB, S)]
        moves += [(Skill.CRAWL, m) for m in (S, M, L)]
        follow = [(Skill.WALK, S), (Skill.CLIMB, S), (Skill.CRAWL, M)]
        result: list[Option] = []
        here = field.at(pose[0], pose[1])
        offers = self.rollout.table.offers
        moves = [(s, m) for s, m in moves if offers(s)]
        follow = [(s, m) for s, m in follow if offers(s)]
        for skill, magnitude in [*moves, (Skill.BACKWARD, S), (Skill.BACKWARD, M)]:
            if not offers(skill):
                continue
            option = self.rollout.score(field, pose, skill, magnitude, goal, 0.0)
            if option is None or skill is banned or self.away(option, here):
                continue
            result.append(option)
        for turn in (Skill.LEFT, Skill.RIGHT):
            if turn is banned or under or not offers(turn):
                continue
            for magnitude in (S, M, L):
                angle, seconds = self.rollout.turn(turn, magnitude)
                if last_turn is not None and last_turn is not turn:
                    seconds += self.s.reversal_cost
                turned = (pose[0], pose[1], pose[2] + angle)
                best = None
                for skill, move_mag in follow:
                    option = self.rollout.score(field, turned, skill, move_mag, goal, seconds)
                    if option is not None and (best is None or option.score < best.score):
                        best = option
                if best is not None:
                    result.append(
                        Option(
                            turn,
                            magnitude,
                            best.score,
                            best.move,
                            best.travelled,
                            best.left,
                            best.reaches_goal,
                            best.crosses,
                        )
                    )
        result.sort(key=lambda o: o.score)
        onward = [o for o in result if o.skill is not Skill.BACKWARD]
        if onward and max(o.travelled for o in onward) >= self.s.boxed_in:
            return onward
        return result

    @staticmethod
    def away(option: Option, here: float) -> bool:
        """A straight move forward that ends further from the target than it starts: never
        worth its seconds (turning first is), though a low estimate of the turning left at its
        end could score it best (walking into the hedge behind the toy, outdoor-1 seed 102)."""
        forward = option.skill is not Skill.BACKWARD and not option.reaches_goal
        return forward and option.left > here

    def back_out(self, option: Option, crawled: float) -> Option:
        """Backing out from under an overhang: as far as the body crawled in."""
        for magnitude in (S, M, L):
            if abs(self.rollout.move(Skill.BACKWARD, magnitude)[0]) >= crawled - 0.05:
                break
        travelled = abs(self.rollout.move(Skill.BACKWARD, magnitude)[0])
        return Option(
            Skill.BACKWARD,
            magnitude,
            option.score,
            (Skill.BACKWARD, magnitude),
            travelled,
            option.left,
            False,
            CellKind.CRAWL,
        )

    def beneath(self, local_map: LocalMap, memory: Memory) -> bool:
        """Is some of the body's length (with a cell's margin) under a mapped overhang?"""
        c, s = math.cos(memory.yaw), math.sin(memory.yaw)
        half = self.s.robot_length / 2 + self.s.map_cell
        return any(
            local_map.kind_at(memory.x + d * c, memory.y + d * s) is CellKind.CRAWL
            for d in np.arange(-half, half + 1e-9, self.s.map_cell / 2)
        )

    def choose(self, memory: Memory, ahead: str) -> Choice | None:
        """The cheapest option on the map as a `Choice` that says what it measured, or None
        when there is no map yet or nothing on it leads anywhere."""
        local_map = memory.local_map
        if local_map is None:
            return None
        goal, target = search.target(memory, self.s)
        start = (memory.start_x, memory.start_y, memory.start_yaw or 0.0)
        field = local_map.cost_to_go(memory.x, memory.y, goal, start)
        last = memory.last
        last_turn = last[0] if last is not None and last[0] in (Skill.LEFT, Skill.RIGHT) else None
        under = memory.crawled > self.s.crawled_under and self.beneath(local_map, memory)
        pose = (memory.x, memory.y, memory.yaw)
        options = self.options(field, pose, goal, last_turn, memory.banned, under)
        squeeze = ""
        if not options:
            field = local_map.cost_to_go(memory.x, memory.y, goal, start, squeeze=True)
            options = self.options(field, pose, goal, last_turn, memory.banned, under)
            squeeze = " (with walls grown a cell less: no wider way is mapped)"
        if not options or not options[0].reaches_goal:
            facing = self.face_goal(field, memory, goal, target)
            if facing is not None:
                return facing
        if not options:
            return None
        best = options[0]
        kept = self.committed(field, pose, goal, memory, best)
        if kept is not None:
            best = kept
        if under and best.skill is Skill.BACKWARD:
            best = self.back_out(best, memory.crawled)
        here = field.at(memory.x, memory.y)
        left = f"{here:.1f} m" if math.isfinite(here) else "unknown"
        move, move_mag = best.move
        if best.reaches_goal:
            then = f"{move.value} {move_mag.value} brings the head to {target}"
        else:
            then = (
                f"{move.value} {move_mag.value} carries the body {best.travelled:.1f} m, leaving "
                f"a {best.left:.1f} m path"
            )
        crossing = {
            CellKind.CLIMB: " over a climbable obstacle",
            CellKind.CRAWL: " under an overhang",
        }.get(best.crosses, "")
        runner_up = next((o for o in options if o.skill is not best.skill), None)
        alternative = (
            f"; the next best, {runner_up.skill.value} {runner_up.magnitude.value}, scores "
            f"{runner_up.score:.1f} s"
            if runner_up is not None
            else ""
        )
        reason = (
            f"{ahead}; on the local map ({local_map.frames} frames) the cheapest path to "
            f"{target}{squeeze} from here is {left}; {then}{crossing} (about {best.score:.1f} s "
            "in all)"
            f"{alternative}"
        )
        plan = [PlanStep(best.skill, best.magnitude, reason)]
        if best.skill is not move:
            plan.append(PlanStep(move, move_mag, "move on along the mapped path"))
        plan.append(PlanStep(Skill.WALK, M, f"continue toward {target}"))
        return Choice(
            best.skill,
            best.magnitude,
            reason,
            plan,
            ["the map only knows what the camera has seen; unseen ground is assumed passable"],
            follow=best.move if best.skill is not move else None,
        )

    def face_goal(
        self,
        field: CostField,
        memory: Memory,
        goal: tuple[float, float] | None,
        target: str = "the toy",
    ) -> Choice | None:
        """Beside the toy's place (path cost 0) but facing away, e.g. after a fixed-length move
        carried the body past it: turn to face it rather than wander off the zone."""
        if goal is None or field.at(memory.x, memory.y) > 1e-6:
            return None
        angle = math.atan2(goal[1] - memory.y, goal[0] - memory.x) - memory.yaw
        bearing = math.atan2(math.sin(angle), math.cos(angle))
        if abs(bearing) <= self.s.turn_free:
            return None
        skill = Skill.LEFT if bearing > 0 else Skill.RIGHT
        turned = {m: abs(self.rollout.turn(skill, m)[0]) for m in (S, M, L)}
        magnitude = min((S, M, L), key=lambda m: abs(abs(bearing) - turned[m]))
        away = math.hypot(goal[0] - memory.x, goal[1] - memory.y)
        reason = (
            f"the body is {away:.2f} m from {target} but faces "
            f"{round(math.degrees(bearing)):+d} deg away from it; turn to face it"
        )
        return Choice(
            skill,
            magnitude,
            reason,
            [PlanStep(skill, magnitude, reason), PlanStep(Skill.WALK, S, f"walk to {target}")],
        )

    def committed(
        self,
        field: CostField,
        pose: tuple[float, float, float],
        goal: tuple[float, float] | None,
        memory: Memory,
        best: Option,
    ) -> Option | None:
        """The move the last turn was chosen for, while the map still allows it and it scores
        within `commit_slack` of the best option now (a sub-goal kept, not re-decided from
        every new view)."""
        outcome = memory.last_outcome
        if memory.commit is None or outcome is None or not outcome.progress:
            return None
        if outcome.skill not in (Skill.LEFT, Skill.RIGHT) or memory.commit[0] is not Skill.WALK:
            return None  # crawls and climbs need lining up: those are decided afresh
        if self.target_changed(memory):
            return None  # the turn was chosen for another target (e.g. the toy came into view)
        kept = self.rollout.score(field, pose, *memory.commit, goal, 0.0)
        if kept is None or kept.score > best.score + self.s.commit_slack:
            return None
        return kept

    def target_changed(self, memory: Memory) -> bool:
        """Has the toy's believed place appeared, gone or moved since the last turn was chosen?"""
        before, now = memory.commit_goal, memory.goal_xy
        if before is None or now is None:
            return (before is None) != (now is None)
        return math.hypot(now[0] - before[0], now[1] - before[1]) > self.s.commit_goal_shift
