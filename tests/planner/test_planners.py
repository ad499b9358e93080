"""Planners end to end over real HTTP: prompts, images and history per method, re-asks."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import pytest

from planner.base import Decision
from planner.clients import ClientSettings, VlmClient, create_client
from planner.errors import PromptError, VlmServerError
from planner.history import HistoryPolicy
from planner.prompts import load_prompts
from planner.random_planner import RandomPlanner
from planner.registry import build_planner
from planner.skills import load_skill_table
from planner.vlm_planner import VlmPlanner
from tests.planner.fake_vlm import FakeVlmServer, Scripted
from tests.planner.frames import observation, write_examples
from vlmpc_types import ExecutionResult, Magnitude, Skill


def client_for(server: FakeVlmServer, **settings: Any) -> VlmClient:
    return create_client(ClientSettings(model=server.spec(), **settings))


async def run(planner: Any, steps: int) -> list[Decision]:
    return [await planner.decide(observation(step)) for step in range(steps)]


async def test_outdoor2_log_replays_to_the_same_nine_decisions(
    fake_vlm: FakeVlmServer, outdoor2: dict[str, Any]
) -> None:
    replies = outdoor2["replies"]
    fake_vlm.push(*replies)
    async with client_for(fake_vlm) as client:
        planner = build_planner("vlm-pc", client=client)
        decisions = await run(planner, 9)
    got = [
        [
            "yes" if d.progress else "no",
            d.skill and d.skill.value,
            d.magnitude and d.magnitude.value,
        ]
        for d in decisions
    ]
    assert got == outdoor2["decisions"]
    assert all(
        d.error is None and d.raw == [reply] for d, reply in zip(decisions, replies, strict=True)
    )
    assert decisions[0].plan[:2] == [(Skill.CRAWL, Magnitude.SMALL), (Skill.WALK, Magnitude.MEDIUM)]

    requests = fake_vlm.requests
    assert len(requests) == 9
    for k, request in enumerate(requests, start=1):
        messages = request.messages
        assert len(request.images()) == k  # query k carries every image so far
        assert [m["role"] for m in messages] == ["user", "assistant"] * (k - 1) + ["user"]
        assert [m["content"] for m in messages if m["role"] == "assistant"] == replies[: k - 1]
        (text,) = request.user_texts()
        expected = (
            outdoor2["initial_prompt"]
            if k == 1
            else outdoor2["reminder_prompt"]
            if k == 7
            else outdoor2["successive_prompt_appendix"]
        )
        assert text == expected, f"query {k}"
        # history is sent unchanged: earlier turns are byte-identical to the previous request
        if k > 1:
            previous = requests[k - 2].messages
            assert messages[: len(previous)] == previous
    assert decisions[6].usage.images_sent == 7
    assert decisions[6].usage.estimated_image_tokens == 7 * 255
    assert decisions[0].usage.image_tokens == 85 and decisions[0].latency_s > 0


async def test_reminder_repeats_every_six_responses(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push(*["yes Walk Small"] * 19)
    async with client_for(fake_vlm) as client:
        await run(build_planner("no-multistep", client=client), 19)
    prompts = load_prompts().for_method("no-multistep")
    texts = [r.user_texts()[0] for r in fake_vlm.requests]
    reminders = [k for k, t in enumerate(texts, start=1) if t.startswith("As a reminder, ")]
    assert reminders == [7, 13, 19]
    assert texts[0] == prompts.initial and texts[6] == prompts.reminder
    assert {t for k, t in enumerate(texts, start=1) if k not in (1, 7, 13, 19)} == {
        prompts.successive
    }
    assert [len(r.images()) for r in fake_vlm.requests] == list(range(1, 20))


async def test_a_skill_the_goal_cut_short_is_told_in_the_next_turn(
    fake_vlm: FakeVlmServer,
) -> None:
    """The detector stopped Walk Large 3.9 s in and the operator said "not reached": the next
    query says so before the image; the one after is the plain successive prompt again."""
    fake_vlm.push("yes Walk Large", "no Left Small", "yes Walk Small")
    walk = load_skill_table().command(Skill.WALK, Magnitude.LARGE)
    async with client_for(fake_vlm) as client:
        planner = build_planner("vlm-pc", client=client)
        await planner.decide(observation(0))
        planner.observe_result(ExecutionResult(walk, 3.9, stopped=True, info={"goal_seen": True}))
        await planner.decide(observation(1))
        planner.observe_result(ExecutionResult(walk, walk.duration))
        await planner.decide(observation(2))
    prompts = load_prompts().for_method("vlm-pc")
    note = prompts.goal_cut_short_text("Walk Large", 3.9, walk.duration)
    assert note.startswith("Note: your last action, Walk Large, was stopped after 3.9 of its")
    assert "the red chew toy within reach" in note
    assert fake_vlm.requests[1].user_texts() == [note, prompts.successive]
    assert fake_vlm.requests[2].user_texts() == [prompts.successive]
    # the note is part of the history the later queries carry
    assert note in fake_vlm.requests[2].user_texts(index=1)


async def test_no_history_sends_one_fresh_prompt_and_image(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push("The bench is low.\nCrawl Small", "Walk Medium", "**Left Large**")
    async with client_for(fake_vlm) as client:
        decisions = await run(build_planner("no-history", client=client), 3)
    assert [(d.skill, d.magnitude, d.progress) for d in decisions] == [
        (Skill.CRAWL, Magnitude.SMALL, None),
        (Skill.WALK, Magnitude.MEDIUM, None),
        (Skill.LEFT, Magnitude.LARGE, None),
    ]
    initial = load_prompts().for_method("no-history").initial
    for request in fake_vlm.requests:
        assert len(request.messages) == 1 and len(request.images()) == 1
        assert request.user_texts() == [initial]
    images = [r.images()[0] for r in fake_vlm.requests]
    assert len(set(images)) == 3  # each query carries its own current frame


async def test_in_context_examples_go_after_the_first_paragraph_once(
    fake_vlm: FakeVlmServer, tmp_path: Path
) -> None:
    folder = write_examples(tmp_path / "ic", ["1_Backward.jpg", "2_Climb.jpg", "3_Crawl_Left.jpg"])
    fake_vlm.push(*["yes Walk Small"] * 8)
    async with client_for(fake_vlm) as client:
        await run(build_planner("vlm-pc+ic", client=client, examples=folder), 8)
    prompts = load_prompts().for_method("vlm-pc+ic")
    first = fake_vlm.requests[0]
    content = first.messages[0]["content"]
    kinds = [part["type"] for part in content]
    assert kinds == ["text", "text"] + ["text", "image_url"] * 3 + ["text", "image_url"]
    texts = first.user_texts()
    assert texts[0] == prompts.initial_head and texts[0].endswith("before doing so.")
    assert texts[1] == prompts.examples_intro
    assert texts[2:5] == [
        "If you see the following, you should command Backward",
        "If you see the following, you should command Climb",
        "If you see the following, you should command Crawl or Left",
    ]
    assert texts[5] == prompts.initial_tail
    # the examples stay in the history; the reminder (query 7) does not repeat them
    assert [len(r.images()) for r in fake_vlm.requests] == [3 + k for k in range(1, 9)]
    assert fake_vlm.requests[6].user_texts() == [prompts.reminder]


async def test_garbled_reply_gets_one_corrective_reask(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push("The bench is low, I would go under it.", "yes Crawl Small", "yes Walk Small")
    async with client_for(fake_vlm) as client:
        planner = build_planner("vlm-pc", client=client)
        assert isinstance(planner, VlmPlanner)
        first, second = await run(planner, 2)
    assert (first.skill, first.magnitude, first.error) == (Skill.CRAWL, Magnitude.SMALL, None)
    assert first.raw == ["The bench is low, I would go under it.", "yes Crawl Small"]
    assert first.reasoning == "The bench is low, I would go under it."
    assert first.usage.calls == 2 and [c.kind for c in first.calls] == ["query", "reask"]
    reask = fake_vlm.requests[1]
    assert [m["role"] for m in reask.messages] == ["user", "assistant", "user"]
    corrective = load_prompts().for_method("vlm-pc").corrective
    assert reask.messages[2]["content"] == [{"type": "text", "text": corrective}]
    assert "yes/no Walk/Crawl/Left/Right/Backward/Climb Small/Medium/Large" in corrective
    # the whole exchange stays in the history the next query carries
    assert len(fake_vlm.requests[2].messages) == 5 and second.skill == Skill.WALK


async def test_empty_replies_twice_become_a_no_motion_decision(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push(Scripted(None), "", "yes Walk Small")
    async with client_for(fake_vlm) as client:
        planner = build_planner("vlm-pc", client=client)
        assert isinstance(planner, VlmPlanner)
        failed = await planner.decide(observation(0))
        assert planner.history == []
        ok = await planner.decide(observation(1))
    assert (failed.skill, failed.magnitude, failed.progress) == (None, None, None)
    assert not failed.is_motion and failed.raw == ["", ""]
    assert failed.error is not None and failed.error.startswith("parse failure")
    assert failed.to_dict()["skill"] is None and failed.to_dict()["error"] == failed.error
    # an empty reply is not put in the history: the re-ask repeats the turn with the correction
    reask = fake_vlm.requests[1]
    assert [m["role"] for m in reask.messages] == ["user"]
    assert reask.user_texts()[-1] == load_prompts().for_method("vlm-pc").corrective
    # the unanswered step left no trace: the next query starts with the Initial Prompt again
    initial = load_prompts().for_method("vlm-pc").initial
    assert fake_vlm.requests[2].user_texts() == [initial]
    assert ok.skill == Skill.WALK and len(fake_vlm.requests[2].messages) == 1


async def test_model_errors_propagate_as_the_error_tree(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push(*[Scripted(None, status=503)] * 2)
    async with client_for(fake_vlm, max_retries=1) as client:
        planner = build_planner("vlm-pc", client=client)
        with pytest.raises(VlmServerError, match="503"):
            await planner.decide(observation(0))


async def test_history_policies_over_a_twenty_step_episode(fake_vlm: FakeVlmServer) -> None:
    figures = {}
    for policy in ("full", "last-5", "budget:8000"):
        fake_vlm.reset()
        fake_vlm.push(*["Clear ahead.\n\n1. Walk (Small)\n\nyes Walk Small"] * 20)
        async with client_for(fake_vlm) as client:
            planner = build_planner("vlm-pc", client=client, history=HistoryPolicy.parse(policy))
            decisions = await run(planner, 20)
        sent = [len(r.images()) for r in fake_vlm.requests]
        assert sent == [d.usage.images_sent for d in decisions]
        figures[policy] = (sent, sum(d.usage.estimated_image_tokens for d in decisions))
    assert figures["full"] == (list(range(1, 21)), 210 * 255)
    assert figures["last-5"] == ([min(k, 5) for k in range(1, 21)], 90 * 255)
    budget_sent, budget_tokens = figures["budget:8000"]
    assert budget_sent[:5] == [1, 2, 3, 4, 5] and max(budget_sent) < 20
    assert budget_tokens < figures["last-5"][1] * 2


async def test_compact_history_sends_under_30_percent_of_full_historys_prompt_tokens(
    fake_vlm: FakeVlmServer, outdoor2: dict[str, Any]
) -> None:
    """The paper's Outdoor 2 replies over 20 steps (as bench/history_tokens.py runs them)."""
    replies = outdoor2["replies"]
    prompt_tokens = {}
    for policy in ("full", "compact"):
        fake_vlm.reset()
        fake_vlm.push(*[replies[i % len(replies)] for i in range(20)])
        async with client_for(fake_vlm) as client:
            planner = build_planner("vlm-pc", client=client, history=HistoryPolicy.parse(policy))
            decisions = await run(planner, 20)
        prompt_tokens[policy] = sum(d.usage.prompt_tokens for d in decisions)
        last = fake_vlm.requests[-1]
    assert prompt_tokens["compact"] <= 0.30 * prompt_tokens["full"]
    assert len(last.images()) == 2  # compact: the last two turns keep their images
    assistant = [m["content"] for m in last.messages if m["role"] == "assistant"]
    assert assistant[-1] == replies[18 % len(replies)]  # the previous answer whole
    skill, magnitude, *_ = assistant[0].split()
    assert (skill, magnitude.rstrip(",")) == (
        decisions[0].skill.value,
        decisions[0].magnitude.value,
    )  # type: ignore[union-attr]
    assert "progress" in assistant[0] and len(assistant[0]) < 140


async def test_requests_stay_under_the_image_limit(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push(*["Clear.\n\nyes Walk Small"] * 6)
    async with client_for(fake_vlm) as client:
        planner = build_planner("vlm-pc", client=client, max_images=3)
        await run(planner, 6)
    assert [len(r.images()) for r in fake_vlm.requests] == [1, 2, 3, 3, 3, 3]
    anthropic = create_client(
        ClientSettings(model=f"anthropic:scripted@{fake_vlm.anthropic_base_url}", api_key="k")  # type: ignore[arg-type]
    )
    async with anthropic:
        assert build_planner("vlm-pc", client=anthropic).max_images == 100  # type: ignore[attr-defined]
        capped = build_planner("vlm-pc", client=anthropic, max_images=20)
        assert capped.max_images == 20  # type: ignore[attr-defined]


async def test_random_planner_is_seeded_and_uniform() -> None:
    seen = observation(0)

    async def pairs(planner: Any, n: int) -> list[tuple[Skill, Magnitude]]:
        out = []
        for _ in range(n):
            d = await planner.decide(seen)
            assert d.skill and d.magnitude and d.usage.calls == 0 and d.error is None
            out.append((d.skill, d.magnitude))
        return out

    a = RandomPlanner(seed=7)
    first = await pairs(a, 900)
    assert first == await pairs(build_planner("random", seed=7), 900)
    assert first != await pairs(build_planner("random", seed=8), 900)
    counts = Counter(first)
    assert len(counts) == 18 and min(counts.values()) > 25  # ~50 expected each
    a.reset()
    assert await pairs(a, 5) == first[:5]
    small = build_planner("random", seed=1, random_magnitude=Magnitude.SMALL)
    assert {m for _, m in await pairs(small, 50)} == {Magnitude.SMALL}


def test_build_planner_errors(fake_vlm: FakeVlmServer, tmp_path: Path) -> None:
    client = client_for(fake_vlm)
    with pytest.raises(PromptError, match="unknown method 'vlm-xx'"):
        build_planner("vlm-xx", client=client)
    with pytest.raises(PromptError, match="needs a folder of labelled example images"):
        build_planner("vlm-pc+ic", client=client)
    with pytest.raises(PromptError, match="vlm-pc\\+ic only"):
        build_planner("vlm-pc", client=client, examples=tmp_path)
    with pytest.raises(ValueError, match="pass a VLM client"):
        build_planner("vlm-pc")


async def test_a_walk_and_turn_table_gets_prompts_that_offer_only_its_skills(
    fake_vlm: FakeVlmServer,
) -> None:
    """The Go2's table (no Crawl, no Climb) is given the `go2` prompts: the model is offered
    four actions, and a reply ending in Crawl is the wrong format, re-asked once, then a
    no-motion step; a Walk in its place is taken."""
    go2 = load_skill_table("go2")
    fake_vlm.push(
        "Under the bench. yes Crawl Small",
        "yes Climb Small",
        "The path is clear. yes Walk Medium",
    )
    async with client_for(fake_vlm) as client:
        planner = build_planner("vlm-pc", client=client, skills=go2)
        assert isinstance(planner, VlmPlanner)
        refused, walked = await run(planner, 2)
    initial = fake_vlm.requests[0].user_texts()[0]
    assert "one of the following four actions: Walk, Left, Right, Backward" in initial
    assert "Crawl" not in initial and "Climb" not in initial
    assert not refused.is_motion and refused.error is not None
    assert "Crawl, which this robot cannot do" in refused.error
    reask = fake_vlm.requests[1].user_texts()[-1]
    assert "yes/no Walk/Left/Right/Backward Small/Medium/Large" in reask
    assert (walked.skill, walked.magnitude) == (Skill.WALK, Magnitude.MEDIUM)
    # prompts that offer the model a skill the table lacks are refused before any call
    with pytest.raises(PromptError, match="offers \\['Walk', 'Left', 'Right', 'Backward'\\]"):
        build_planner("vlm-pc", client=client, skills=go2, prompts=load_prompts("paper"))
