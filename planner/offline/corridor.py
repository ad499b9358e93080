"""What one frame's corridors say to do: the moves the rules (`strategy.py`) are built from.

Each method turns a judged path (a corridor swept along one heading, `perception.PathReport`)
and the episode memory into a `Choice` that writes what it measured: walk on, climb, crawl,
walk closer, back off, or turn toward the passable heading nearest the way forward (keeping to
one side per obstacle). Without depth, `blind` walks and cycles Climb -> Crawl -> a turn on
trouble. Strategies that failed at a place are skipped there.
"""

from __future__ import annotations

from planner.offline.choice import Choice, deg, describe_path, side_skill
from planner.offline.memory import Memory, PlanStep
from planner.offline.perception import ObstacleKind, PathReport, Scene
from planner.offline.progress import FORWARD_SKILLS, TURN_SKILLS
from planner.offline.settings import OfflineSettings
from planner.skills import SkillTable
from vlmpc_types import Magnitude, Skill

S, M, L = Magnitude.SMALL, Magnitude.MEDIUM, Magnitude.LARGE


class Corridor:
    """The corridor moves; stateless (all episode state is in the `Memory` passed in)."""

    def __init__(self, settings: OfflineSettings, table: SkillTable) -> None:
        self.s = settings
        self.table = table

    def distance(self, skill: Skill, magnitude: Magnitude) -> float:
        """How far a straight skill goes; 0 for one the table does not offer (it is never
        chosen: `offered.py`)."""
        if not self.table.offers(skill):
            return 0.0
        command = self.table.command(skill, magnitude)
        return abs(command.vx) * command.duration

    def turn_angle(self, skill: Skill, magnitude: Magnitude) -> float:
        if not self.table.offers(skill):
            return 0.0
        command = self.table.command(skill, magnitude)
        return command.yaw_speed * command.duration

    def target(self, memory: Memory) -> float:
        """The heading of the way forward, relative to the body."""
        return memory.target_heading(
            self.s.goal_memory_steps, self.s.pursuit_distance, self.s.max_cut_back
        )

    def turn_magnitude(self, angle: float) -> Magnitude:
        """The turn size that leaves the heading nearest `angle` (turns come in fixed sizes)."""
        skill = Skill.LEFT if angle > 0 else Skill.RIGHT
        return min((S, M, L), key=lambda m: abs(angle - self.turn_angle(skill, m)))

    def crawl_magnitude(self, distance: float) -> Magnitude:
        for magnitude in (S, M):
            if self.distance(Skill.CRAWL, magnitude) >= distance:
                return magnitude
        return L

    def walk_magnitude(self, free: float) -> Magnitude:
        return M if free >= self.distance(Skill.WALK, M) + self.s.walk_room else S

    def passable(self, path: PathReport, memory: Memory) -> bool:
        if path.kind is ObstacleKind.NONE:
            return path.distance >= self.s.passable_distance
        if path.kind is ObstacleKind.CLIMBABLE:
            return not memory.failed_here(Skill.CLIMB, self.s.place_radius)
        if path.kind is ObstacleKind.OVERHANG and path.closed is None:
            return not memory.failed_here(Skill.CRAWL, self.s.place_radius)
        return path.distance >= self.s.passable_distance

    def back_off(self, memory: Memory, why: str) -> Choice:
        """Backward (from under an overhang as far as it crawled in), then try something else."""
        crawled = memory.crawled
        magnitude = S
        if crawled > self.distance(Skill.BACKWARD, M):
            magnitude = L
        elif crawled > self.distance(Skill.BACKWARD, S):
            magnitude = M
        failed = memory.last[0] if memory.last else Skill.WALK
        side = memory.turn_side or 1
        return Choice(
            Skill.BACKWARD,
            magnitude,
            f"{why}: the body is probably stuck, so back off before trying something other "
            f"than {failed.value}",
            [
                PlanStep(Skill.BACKWARD, magnitude, "get clear of what is holding the body"),
                PlanStep(side_skill(side), S, f"face away from where {failed.value} failed"),
                PlanStep(Skill.WALK, S, "go around the obstacle"),
            ],
            [f"the obstacle may reach further to the {side_skill(side).value.lower()}"],
        )

    def crawl(self, path: PathReport, why: str) -> Choice:
        needed = path.distance + self.s.overhang_depth + self.s.robot_length
        magnitude = self.crawl_magnitude(needed)
        return Choice(
            Skill.CRAWL,
            magnitude,
            f"{why}; crawl under it",
            [
                PlanStep(Skill.CRAWL, M, "keep crawling until the whole body is through"),
                PlanStep(Skill.WALK, M, "walk on toward the toy"),
            ],
            ["the space under it may be a dead end", "the body may not fit"],
            crawl_needed=needed,
        )

    def forward(self, scene: Scene, memory: Memory, path: PathReport, prefix: str = "") -> Choice:
        """Deal with what the corridor ahead meets."""
        seen = prefix + describe_path(path)
        radius = self.s.place_radius
        if not scene.has_depth:
            return self.blind(memory)
        if path.kind is ObstacleKind.NONE and path.distance < self.s.close_range:
            return self.go_around(
                scene, memory, f"no ground is visible beyond {path.distance:.1f} m ahead"
            )
        if path.kind is ObstacleKind.NONE:
            magnitude = self.walk_magnitude(path.distance)
            if abs(self.target(memory)) > self.s.heading_tolerance:
                magnitude = S  # on a detour: only far enough to pass the obstacle's edge
            return Choice(
                Skill.WALK,
                magnitude,
                f"{seen}; walk",
                [PlanStep(Skill.WALK, M, "keep making progress in the starting direction")],
                ["an obstacle may appear that the camera cannot see yet"],
            )
        climb_ok = not memory.failed_here(Skill.CLIMB, radius)
        crawl_ok = not memory.failed_here(Skill.CRAWL, radius) and path.closed is None
        if path.kind is ObstacleKind.CLIMBABLE and climb_ok:
            if path.distance <= self.s.climb_distance:
                return Choice(
                    Skill.CLIMB,
                    S,
                    f"{seen}; climb over it",
                    [PlanStep(Skill.WALK, M, "walk on once over it")],
                    ["it may be taller than it looks", "there may be more behind it"],
                )
        elif path.kind is ObstacleKind.OVERHANG and crawl_ok:
            if path.distance <= self.distance(Skill.CRAWL, L):
                return self.crawl(path, seen)
        elif path.distance < self.distance(Skill.WALK, S) + self.s.wall_margin and not (
            self.sidestep(memory, path)
        ):
            if path.kind is ObstacleKind.CLIMBABLE or (
                path.kind is ObstacleKind.OVERHANG and path.closed is None
            ):
                seen += ", but that failed here before"
            return self.go_around(scene, memory, seen)
        approach = max(path.distance - self.s.wall_margin, 0.0)
        return Choice(
            Skill.WALK,
            self.walk_magnitude(approach),
            f"{seen}; walk closer before dealing with it",
            [PlanStep(Skill.WALK, S, "approach the obstacle")],
        )

    def sidestep(self, memory: Memory, path: PathReport) -> bool:
        """On a detour, facing away from the way forward, a short free stretch is worth walking:
        it carries the body sideways past the obstacle even if the walk ends at a wall."""
        detour = abs(self.target(memory)) > max(self.s.heading_tolerance, self.s.sidestep_angle)
        last = memory.last
        turned = last is not None and last[0] in TURN_SKILLS
        return detour and turned and path.distance >= self.s.sidestep_distance

    def go_around(self, scene: Scene, memory: Memory, why: str) -> Choice:
        """Turn toward the free heading nearest the way forward, keeping to one side."""
        target = self.target(memory)
        options = [p for p in scene.paths if p.heading != 0.0 and self.passable(p, memory)]
        side = memory.turn_side
        if options:

            def cost(path: PathReport) -> float:
                other_side = side != 0 and path.heading * side < 0
                return abs(path.heading - target) + (self.s.other_side_cost if other_side else 0.0)

            best = min(options, key=cost)
            side = 1 if best.heading > 0 else -1
            found = f"the heading {deg(best.heading)} deg is passable"
        else:
            if not side:
                left = [p.distance for p in scene.paths if p.heading > 0]
                right = [p.distance for p in scene.paths if p.heading < 0]
                side = 1 if sum(left) >= sum(right) else -1
                if abs(target) > self.s.heading_tolerance:
                    side = 1 if target > 0 else -1
            found = "no passable heading is in view"
        turn = self.turn_angle(side_skill(side), S)
        if abs(memory.heading + turn) > self.s.max_detour:
            side = -side
            found += f"; already {deg(memory.heading)} deg off, so try the other side"
        skill = side_skill(side)
        return Choice(
            skill,
            S,
            f"{why}; {found}, so turn {skill.value.lower()} to go around",
            [
                PlanStep(Skill.WALK, S, "walk past the obstacle's edge"),
                PlanStep(side_skill(-side), S, "turn back to the starting direction"),
                PlanStep(Skill.WALK, M, "continue toward the toy"),
            ],
            ["the obstacle may extend further than the camera sees"],
            turn_side=side,
        )

    def blind(self, memory: Memory) -> Choice:
        """No depth: walk, and on trouble cycle Climb -> Crawl -> a turn (the stuck rules)."""
        last = memory.last
        if last is not None and last[0] in FORWARD_SKILLS and memory.streak:
            order = [Skill.CLIMB, Skill.CRAWL, Skill.LEFT]
            for skill in order:
                if not memory.failed_here(skill, self.s.place_radius) and skill != last[0]:
                    return Choice(skill, S, f"no depth; {last[0].value} failed, try {skill.value}")
        return Choice(Skill.WALK, S, "no depth image; walk and watch for progress")
