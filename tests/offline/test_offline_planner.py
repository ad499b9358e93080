"""The offline planner on synthetic frames: each scene kind gets the skill the paper's prompt asks
for, the reply reads like a VLM-PC reply, and being stuck leads to Backward and a new strategy."""

from __future__ import annotations

import asyncio
import math
import re
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from planner.base import Decision
from planner.offline import OfflinePlanner, OfflineSettings
from planner.parsing import extract_plan, parse_reply
from tests.offline import synthetic as syn
from vlmpc_types import ExecutionResult, Magnitude, Observation, Pose, Skill


def decide(boxes: list[syn.Box], **kwargs: Any) -> Decision:
    return OfflinePlanner().decide_sync(syn.observation(boxes, pose=Pose(0, 0, 0), **kwargs))


def assert_reply_matches(decision: Decision) -> None:
    (text,) = decision.raw
    words = re.findall(r"[A-Za-z]+", text)[-3:]
    assert words == [
        "yes" if decision.progress else "no",
        decision.skill.value if decision.skill else "",
        decision.magnitude.value if decision.magnitude else "",
    ]
    assert text.rstrip().splitlines()[-1] == " ".join(words)
    parsed = parse_reply(text)
    assert (parsed.skill, parsed.magnitude, parsed.progress) == (
        decision.skill,
        decision.magnitude,
        decision.progress,
    )
    assert extract_plan(text) == decision.plan
    assert decision.plan[0] == (decision.skill, decision.magnitude)
    assert "## Analysis:" in text and "Multi-Step Plan:" in text


def test_free_path_walks() -> None:
    decision = decide([])
    assert decision.skill is Skill.WALK
    assert "free" in decision.raw[0]
    assert_reply_matches(decision)


def test_wall_ahead_turns() -> None:
    decision = decide([syn.wall(0.9)])
    assert decision.skill in (Skill.LEFT, Skill.RIGHT)
    assert "blocked" in decision.raw[0]
    assert_reply_matches(decision)


def test_wall_with_an_opening_on_the_left_turns_left() -> None:
    decision = decide([syn.Box(0.9, 1.1, -3.0, 0.5, 0.0, 1.0)])
    assert decision.skill is Skill.LEFT


def test_low_step_climbs_and_says_what_it_measured() -> None:
    decision = decide([syn.step(0.9, 0.08)])
    assert decision.skill is Skill.CLIMB
    text = decision.raw[0]
    match = re.search(r"obstacle (\d\.\d\d) m ahead, (\d\.\d\d) m high: climbable", text)
    assert match, text
    assert float(match.group(1)) == pytest.approx(0.9, abs=0.1)
    assert float(match.group(2)) == pytest.approx(0.08, abs=0.02)
    assert_reply_matches(decision)


def test_step_too_tall_to_climb_goes_around() -> None:
    decision = decide([syn.step(0.9, 0.22)])
    assert decision.skill in (Skill.LEFT, Skill.RIGHT)


def test_overhang_with_clearance_crawls() -> None:
    decision = decide([syn.overhang(0.8, underside=0.28)])
    assert decision.skill is Skill.CRAWL
    assert "crawlable" in decision.raw[0]
    assert_reply_matches(decision)


def test_overhang_too_low_does_not_crawl() -> None:
    decision = decide([syn.overhang(0.8, underside=0.16)])
    assert decision.skill is not Skill.CRAWL
    assert decision.skill in (Skill.LEFT, Skill.RIGHT)
    assert "too low to crawl" in decision.raw[0]


def test_gap_narrower_than_the_body_is_not_walked_through() -> None:
    stools = [syn.Box(0.9, 1.2, 0.11, 0.5, 0.0, 0.45), syn.Box(0.9, 1.2, -0.5, -0.11, 0.0, 0.45)]
    assert decide(stools).skill in (Skill.LEFT, Skill.RIGHT)
    wide = [syn.Box(0.9, 1.2, 0.3, 0.7, 0.0, 0.45), syn.Box(0.9, 1.2, -0.7, -0.3, 0.0, 0.45)]
    assert decide(wide).skill is Skill.WALK


def test_goal_centred_walks_toward_it() -> None:
    decision = decide([syn.toy(2.0)])
    assert decision.skill is Skill.WALK
    assert "red chew toy is visible at +0 deg, about 2." in decision.raw[0]
    assert_reply_matches(decision)


def test_goal_off_to_the_side_turns_toward_it() -> None:
    bearing = math.radians(35)
    left = decide([syn.toy(1.8, 1.8 * math.tan(bearing))])
    right = decide([syn.toy(1.8, -1.8 * math.tan(bearing))])
    assert (left.skill, right.skill) == (Skill.LEFT, Skill.RIGHT)


def test_goal_behind_a_step_climbs_first() -> None:
    decision = decide([syn.step(0.7, 0.09, length=0.3), syn.toy(2.5)])
    assert decision.skill is Skill.CLIMB


def test_three_steps_without_progress_back_off_then_try_something_else() -> None:
    planner = OfflinePlanner()
    frame = syn.observation([], pose=Pose(1.0, 2.0, 0.3))
    skills = []
    for step in range(5):
        decision = planner.decide_sync(
            Observation(frame.rgb, float(step), step, frame.depth, frame.pose, frame.intrinsics)
        )
        assert decision.skill is not None
        skills.append(decision.skill)
        assert decision.progress is (step == 0)
        assert_reply_matches(decision)
    assert skills[0] is Skill.WALK
    assert Skill.BACKWARD in skills[1:4]
    back = skills.index(Skill.BACKWARD)
    assert skills[back + 1] is not skills[back - 1]
    assert skills[back + 1] is not Skill.BACKWARD


def test_dead_end_under_an_overhang_backs_out_and_does_not_crawl_there_again() -> None:
    planner = OfflinePlanner()
    bench = [syn.overhang(0.5, underside=0.28)]
    first = planner.decide_sync(syn.observation(bench, pose=Pose(0, 0, 0)))
    assert first.skill is Skill.CRAWL
    low = syn.intrinsics(cam_height=0.195)
    dead_end = syn.observation([syn.wall(0.4)], pose=Pose(1.0, 0, 0), step=1, camera=low)
    out = planner.decide_sync(dead_end)
    assert out.skill is Skill.BACKWARD
    assert out.magnitude in (Magnitude.MEDIUM, Magnitude.LARGE)
    again = planner.decide_sync(syn.observation(bench, pose=Pose(0.0, 0, 0), step=2))
    assert again.skill in (Skill.LEFT, Skill.RIGHT)


def test_turn_back_to_the_start_direction_after_a_detour() -> None:
    planner = OfflinePlanner()
    planner.decide_sync(syn.observation([syn.wall(0.8)], pose=Pose(0, 0, 0)))
    turned = planner.decide_sync(syn.observation([], pose=Pose(0, 0, 0.75), step=1))
    assert turned.skill is Skill.WALK
    walked = syn.observation([], pose=Pose(1.0, 0.9, 0.75), step=2)
    assert planner.decide_sync(walked).skill is Skill.RIGHT


def test_without_depth_it_still_answers_in_form() -> None:
    decision = decide([syn.toy(2.0)], with_depth=False)
    assert decision.skill is Skill.WALK
    assert_reply_matches(decision)
    assert "no depth image" in decision.raw[0]


def test_uses_the_backends_execution_result_for_progress() -> None:
    planner = OfflinePlanner()
    frame = syn.observation([], pose=None)
    first = planner.decide_sync(frame)
    assert first.skill is Skill.WALK and first.magnitude is not None
    command = planner.skills.command(first.skill, first.magnitude)
    planner.observe_result(
        ExecutionResult(command, command.duration, Pose(0, 0, 0), Pose(0.02, 0, 0))
    )
    second = planner.decide_sync(syn.observation([], pose=None, step=1))
    assert second.progress is False
    assert "moved 0.02 m" in second.raw[0]


class _Forbidden(dict[str, Any]):
    def __getitem__(self, key: str) -> Any:
        raise AssertionError(f"the offline planner read extras[{key!r}]")

    def get(self, key: str, default: Any = None) -> Any:
        raise AssertionError(f"the offline planner read extras[{key!r}]")

    def __contains__(self, key: object) -> bool:
        raise AssertionError("the offline planner looked into extras")

    def __iter__(self) -> Any:
        raise AssertionError("the offline planner looked into extras")


def test_reads_no_ground_truth_from_extras() -> None:
    frame = syn.observation([syn.step(0.9, 0.08)], pose=Pose(0, 0, 0))
    guarded = Observation(
        frame.rgb, 0.0, 0, frame.depth, frame.pose, frame.intrinsics, extras=_Forbidden()
    )
    assert OfflinePlanner().decide_sync(guarded).skill is Skill.CLIMB


async def test_async_decide_matches_sync_and_cancelling_leaves_state_alone() -> None:
    frame = syn.observation([syn.step(0.9, 0.08)], pose=Pose(0, 0, 0))
    planner = OfflinePlanner()
    task = asyncio.ensure_future(planner.decide(frame))
    task.cancel()
    with pytest.raises(asyncio.CancelledError):
        await task
    decision = await planner.decide(frame)
    assert decision.raw == OfflinePlanner().decide_sync(frame).raw
    assert "This is the first step" in decision.raw[0]
    assert planner.method == "offline" and planner.uses_model is False


def test_reset_forgets_the_episode() -> None:
    planner = OfflinePlanner()
    frame = syn.observation([], pose=Pose(0, 0, 0))
    planner.decide_sync(frame)
    planner.reset()
    assert "This is the first step" in planner.decide_sync(frame).raw[0]


def test_settings_are_validated() -> None:
    with pytest.raises(ValidationError, match="climbable_height"):
        OfflineSettings(climbable_height=0.5)
    with pytest.raises(ValidationError):
        OfflineSettings(unknown=1.0)  # type: ignore[call-arg]
    assert OfflineSettings().corridor_half_width == pytest.approx(0.19)


def test_larger_images_and_noise_give_the_same_judgement() -> None:
    rng = np.random.default_rng(7)
    cam = syn.intrinsics(640, 480)
    frame = syn.observation([syn.step(0.9, 0.08)], pose=Pose(0, 0, 0), camera=cam)
    assert frame.depth is not None
    noisy = frame.depth + rng.normal(0, 0.004, frame.depth.shape).astype(np.float32)
    noisy_frame = Observation(frame.rgb, 0.0, 0, noisy, frame.pose, cam)
    assert OfflinePlanner().decide_sync(noisy_frame).skill is Skill.CLIMB


def test_gentle_ramp_is_walked_up_not_avoided() -> None:
    # a 14 degree ramp up to 0.3 m, as 1 cm risers every 4 cm
    ramp = [syn.Box(0.8 + 0.04 * k, 3.0, -1.5, 1.5, 0.0, 0.01 * (k + 1)) for k in range(30)]
    decision = decide(ramp)
    assert decision.skill in (Skill.WALK, Skill.CLIMB)


def test_overhang_closed_at_the_back_is_a_dead_end_not_crawled() -> None:
    couch = [syn.overhang(0.9, underside=0.28, depth=0.9), syn.Box(1.6, 1.8, -1.0, 1.0, 0.0, 0.42)]
    decision = decide(couch)
    assert decision.skill in (Skill.LEFT, Skill.RIGHT)
    assert "a dead end" in decision.raw[0]
