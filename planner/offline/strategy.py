"""The offline planner's rules: from a judged scene and the episode memory to one skill and a plan.

Each rule takes (scene, memory) and returns a `Choice` or nothing; the first that answers wins.
In order:
1. a loop without motion -> the recovery ladder's next rung (`recovery.py`);
2. with depth and a local map, not stuck -> the cheapest skill on the map (`navigate.py`);
then the corridor rules of VLM-PC's prompt, judged on this frame alone (`corridor.py`):
3. the camera is obscured -> Backward;
4. the last skills made no progress `stuck_steps_before_backoff` times -> Backward (backing out
   of an overhang by as far as it crawled in);
5. one non-progress step -> a different strategy for the same obstacle (Climb when walking was
   blocked by something the camera cannot see, Crawl after crawling, else go around);
6. just crawled -> keep crawling until the body is through, or back out of a dead end;
7. the red toy in view -> turn toward it, or walk (climb, crawl) to it;
8. turned away from the way forward and it is free again -> turn back;
9. what the corridor ahead meets (`Corridor.forward`).
A corridor rule's choice is then steadied: not a third turn alternating left and right, and
after Backward never the skill that came just before it. A rule whose choice needs a skill the
robot's table does not offer (the Go2's Crawl and Climb) does not answer (`offered.py`).
"""

from __future__ import annotations

from collections.abc import Callable

from planner.offline.choice import Choice, deg, describe_path, side_skill
from planner.offline.corridor import Corridor
from planner.offline.memory import Memory, PlanStep
from planner.offline.navigate import Navigator
from planner.offline.offered import fit, substitute
from planner.offline.perception import ObstacleKind, Scene
from planner.offline.progress import TURN_SKILLS
from planner.offline.recovery import Recovery
from planner.offline.settings import OfflineSettings
from planner.skills import SkillTable
from vlmpc_types import Magnitude, Skill

S, M, L = Magnitude.SMALL, Magnitude.MEDIUM, Magnitude.LARGE

#: a rule: (scene, memory) -> the choice, or None when it does not apply
Rule = Callable[[Scene, Memory], Choice | None]


class Strategy:
    """Applies the rules in order. Stateless itself: all episode state is in the `Memory`."""

    def __init__(self, settings: OfflineSettings, table: SkillTable) -> None:
        self.s = settings
        self.table = table
        self.corridor = Corridor(settings, table)
        self.navigator = Navigator(settings, table)
        self.recovery = Recovery(settings)
        #: rules whose choice is taken as it is
        self.planners: tuple[Rule, ...] = (self.recovery_rung, self.on_the_map)
        #: the corridor rules, whose choice is steadied; the last always answers
        self.rules: tuple[Rule, ...] = (
            self.obscured,
            self.stuck,
            self.retry,
            self.under_overhang,
            self.toward_goal,
            self.turn_back,
            self.ahead,
        )

    def distance(self, skill: Skill, magnitude: Magnitude) -> float:
        return self.corridor.distance(skill, magnitude)

    def choose(self, scene: Scene, memory: Memory) -> Choice:
        """The next skill for this scene, given what the episode has shown so far."""
        unoffered: Choice | None = None
        for rule in self.planners:
            choice = rule(scene, memory)
            fitted = None if choice is None else fit(choice, self.table)
            if fitted is not None:
                return fitted
            unoffered = unoffered or choice
        for rule in self.rules:
            choice = rule(scene, memory)
            if choice is None:
                continue
            fitted = fit(self.steady(scene, memory, choice), self.table)
            if fitted is not None:
                return fitted
            unoffered = unoffered or choice
        if unoffered is None:
            raise AssertionError("the last corridor rule always answers")
        return substitute(unoffered, self.table, memory.turn_side)

    # --- rules taken as they are ---------------------------------------------------------------

    def recovery_rung(self, scene: Scene, memory: Memory) -> Choice | None:
        return None if scene.obscured else self.recovery.step(memory)

    def on_the_map(self, scene: Scene, memory: Memory) -> Choice | None:
        stuck = memory.streak >= self.s.stuck_steps_before_backoff
        if not self.s.use_local_map or not scene.has_depth or scene.obscured or stuck:
            return None
        return self.navigator.choose(memory, describe_path(scene.ahead))

    # --- the corridor rules --------------------------------------------------------------------

    def obscured(self, scene: Scene, memory: Memory) -> Choice | None:
        if not scene.obscured:
            return None
        last = memory.last
        if last is not None and last[0] is Skill.BACKWARD and memory.streak:
            return self.corridor.go_around(
                scene, memory, "the camera is still obscured after Backward"
            )
        return Choice(Skill.BACKWARD, S, "the camera view is obscured; back off to see")

    def stuck(self, scene: Scene, memory: Memory) -> Choice | None:
        last = memory.last
        if last is None or memory.streak < self.s.stuck_steps_before_backoff:
            return None
        if last[0] is not Skill.BACKWARD:
            return self.corridor.back_off(memory, f"{memory.streak} steps without progress")
        return self.corridor.go_around(scene, memory, "backing off made no progress either")

    def retry(self, scene: Scene, memory: Memory) -> Choice | None:
        """After one step without progress: another way past the same obstacle."""
        if memory.last is None or memory.streak != 1:
            return None
        failed = memory.last[0]
        ahead = scene.ahead
        corridor, radius = self.corridor, self.s.place_radius
        if failed is Skill.WALK:
            near = ahead.kind is not ObstacleKind.NONE and ahead.distance < self.s.close_range
            if memory.crawled > self.s.crawled_under:
                return Choice(
                    Skill.CRAWL,
                    M,
                    "walking made no progress just after crawling: the body is still under "
                    "the overhang, so keep crawling",
                    [PlanStep(Skill.WALK, S, "stand up and walk once clear")],
                )
            if not memory.failed_here(Skill.CLIMB, radius) and (
                not near or ahead.kind is ObstacleKind.CLIMBABLE
            ):
                return Choice(
                    Skill.CLIMB,
                    S,
                    "walking made no progress although the view ahead looks passable: something "
                    "low below the camera's view is probably blocking the legs, so climb",
                    [PlanStep(Skill.WALK, S, "walk on once over it")],
                    ["the blockage may be too tall to climb"],
                )
            return corridor.go_around(scene, memory, "walking made no progress")
        if failed is Skill.CLIMB:
            if (
                ahead.kind is ObstacleKind.OVERHANG
                and ahead.closed is None
                and not memory.failed_here(Skill.CRAWL, radius)
            ):
                return corridor.crawl(ahead, "climbing made no progress but there is room below")
            return corridor.go_around(scene, memory, "climbing made no progress")
        if failed is Skill.CRAWL:
            return corridor.go_around(scene, memory, "crawling made no progress")
        if failed in TURN_SKILLS:
            return Choice(
                Skill.BACKWARD, S, f"turning {failed.value} made no progress: back off to turn"
            )
        return None

    def under_overhang(self, scene: Scene, memory: Memory) -> Choice | None:
        """Just crawled: keep going until the whole body is through, or back out of a dead end."""
        last = memory.last
        if memory.crawled <= self.s.crawled_under or last is None or last[0] is not Skill.CRAWL:
            return None
        ahead = scene.ahead
        blocked = ahead.kind in (ObstacleKind.BLOCKED, ObstacleKind.LOW_OVERHANG)
        needed = memory.crawl_needed or self.s.overhang_depth + self.s.robot_length
        if blocked and ahead.distance < self.s.dead_end_distance and memory.crawled < needed:
            return self.corridor.back_off(
                memory, f"dead end under the overhang: {describe_path(ahead)}"
            )
        still_under = ahead.kind is ObstacleKind.OVERHANG and ahead.distance < self.s.close_range
        if memory.crawled < needed or still_under:
            remaining = max(needed - memory.crawled, self.s.crawl_on)
            return Choice(
                Skill.CRAWL,
                self.corridor.crawl_magnitude(remaining),
                f"crawled {memory.crawled:.2f} m so far; the body needs about {remaining:.1f} m "
                "more to clear the overhang",
                [PlanStep(Skill.WALK, S, "walk on once the body is clear")],
                ["the overhang may be a dead end"],
            )
        return None

    def toward_goal(self, scene: Scene, memory: Memory) -> Choice | None:
        goal = scene.goal
        if goal is None:
            return None
        corridor, reach_margin = self.corridor, self.s.reach_margin
        where = f"{deg(goal.bearing)} deg"
        far = f", about {goal.distance:.1f} m away" if goal.distance is not None else ""
        seen = f"the red toy is in view at {where}{far}"
        toward = scene.toward(goal.bearing)
        in_scan = abs(goal.bearing) <= self.s.scan_half_angle + self.s.goal_view_margin
        reach_goal = goal.distance is not None and toward.distance >= goal.distance - reach_margin
        off = abs(goal.bearing) > self.s.goal_bearing_tolerance
        if off and in_scan and not (reach_goal or corridor.passable(toward, memory)):
            return corridor.forward(scene, memory, scene.ahead, f"{seen} behind an obstacle; ")
        if off:
            return Choice(
                side_skill(1 if goal.bearing > 0 else -1),
                corridor.turn_magnitude(goal.bearing),
                f"{seen}; turn toward it",
                [PlanStep(Skill.WALK, S, "walk to the toy")],
                ["an obstacle may stand between the robot and the toy"],
            )
        ahead = scene.ahead
        reach = goal.distance if goal.distance is not None else self.s.close_range
        if ahead.kind is ObstacleKind.NONE or ahead.distance >= reach - reach_margin:
            return Choice(
                Skill.WALK,
                corridor.walk_magnitude(min(reach, max(ahead.distance, reach))),
                f"{seen} and the way to it is clear; walk toward it",
                [PlanStep(Skill.WALK, S, "close the last metre to the toy")],
            )
        return corridor.forward(scene, memory, ahead, prefix=f"{seen}, but ")

    def turn_back(self, scene: Scene, memory: Memory) -> Choice | None:
        """Turn back toward the way forward once the detour has carried the robot on."""
        target = self.corridor.target(memory)
        if abs(target) <= self.s.heading_tolerance:
            return None
        last = memory.last
        side = 1 if target > 0 else -1
        just_turned = last is not None and last[0] in TURN_SKILLS
        just_turned_away = just_turned and last is not None and last[0] is not side_skill(side)
        if just_turned_away and memory.advanced_since_turn < self.s.look_back_after:
            return None
        if abs(target) <= self.s.scan_half_angle + self.s.target_view_margin:
            path = scene.toward(target)
            if not self.corridor.passable(path, memory):
                return None
            seen = describe_path(path)
        else:
            if memory.advanced_since_turn < self.s.look_back_after and not just_turned:
                return None
            seen = "that direction is out of view"
        return Choice(
            side_skill(side),
            self.corridor.turn_magnitude(target),
            f"the way forward is {deg(target)} deg from here and {seen}; turn back toward it",
            [PlanStep(Skill.WALK, M, "continue in the starting direction")],
            ["the obstacle may still be in the way"],
        )

    def ahead(self, scene: Scene, memory: Memory) -> Choice | None:
        return self.corridor.forward(scene, memory, scene.ahead)

    # --- steadying a corridor rule's choice -------------------------------------------------------

    def steady(self, scene: Scene, memory: Memory, choice: Choice) -> Choice:
        """Not a third turn alternating left and right; after Backward, not the skill before it."""
        if self._dithering(memory, choice):
            ahead = self.corridor.forward(scene, memory, scene.ahead)
            if ahead.skill not in TURN_SKILLS:
                ahead.reason = f"turning back and forth does not help; {ahead.reason}"
                choice = ahead
            else:
                keep = memory.history[-1][0]
                choice = Choice(
                    keep,
                    S,
                    f"{choice.reason}; but turning back and forth does not help, so keep turning "
                    f"{keep.value.lower()} to look further that way",
                    turn_side=1 if keep is Skill.LEFT else -1,
                )
        if memory.banned is not None and choice.skill is memory.banned:
            choice = self.corridor.go_around(
                scene,
                memory,
                f"{choice.reason}; but {choice.skill.value} came just before "
                "Backward, so not again at once",
            )
            if choice.skill is memory.banned:
                side = -1 if choice.skill is Skill.LEFT else 1
                choice = Choice(side_skill(side), S, f"{choice.reason}; turn the other way")
        return choice

    @staticmethod
    def _dithering(memory: Memory, choice: Choice) -> bool:
        """Would this be the third turn in a row alternating left and right?"""
        recent = [skill for skill, _, _ in memory.history[-2:]]
        if len(recent) < 2 or choice.skill not in TURN_SKILLS:
            return False
        return (
            recent[0] in TURN_SKILLS
            and recent[1] in TURN_SKILLS
            and recent[0] is not recent[1]
            and choice.skill is recent[0]
        )
