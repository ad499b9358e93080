"""Operator control through REST on the fake backend: stop, e-stop, pause/resume, success,
override; failure rules; the single-life rule; auth and validation errors."""

from __future__ import annotations

import asyncio
import time

from server.events import ApprovalRequestEvent, EpisodeStateEvent, StepRecordedEvent
from tests.server.fakes import garbled, walk
from tests.server.harness import Lab, LiveServer, next_event


async def _wait_moving(lab: Lab, index: int = 0) -> None:
    """The robot is built when the episode is created; wait until its first skill starts."""
    await asyncio.wait_for(lab.robots[index].started.wait(), 10)


async def test_stop_mid_skill_leaves_robot_still(server: LiveServer, lab: Lab) -> None:
    lab.time_scale = 1.0  # a Walk Small takes 3 s of wall time
    created = await server.create()
    await _wait_moving(lab)
    t0 = time.monotonic()
    stopped = await server.control(created["id"], "stop")
    elapsed = time.monotonic() - t0
    assert stopped["state"] == "stopped", stopped
    assert stopped["end_reason"] == "operator stop"
    # The robot must be still within 100 ms; the reply also waits for the cut-short step and
    # the end to be committed, which a loaded database may take longer over (PostgreSQL
    # beside a full test run: 1.11 s once).
    robot = lab.robots[0]
    assert not robot.moving
    assert robot.stops and robot.stops[0] - t0 < 0.1
    assert elapsed < 2.0, elapsed
    detail = await server.get(created["id"])
    assert detail["steps"][-1]["stopped"] is True
    assert detail["steps"][-1]["error"] == "stopped during the skill"


async def test_estop_uses_the_damping_stop(server: LiveServer, lab: Lab) -> None:
    lab.time_scale = 1.0
    created = await server.create()
    await _wait_moving(lab)
    ended = await server.control(created["id"], "estop")
    assert ended["state"] == "stopped"
    assert ended["end_reason"] == "e-stop"
    assert lab.robots[0].estops


async def test_pause_takes_effect_between_steps_and_resume_continues(
    server: LiveServer, lab: Lab
) -> None:
    lab.time_scale = 0.05
    subscription = server.app_state().bus.subscribe()
    created = await server.create(budget_s=30.0)
    episode_id = created["id"]
    await _wait_moving(lab)
    paused = await server.control(episode_id, "pause")
    assert paused["pause_requested"] is True
    runner = server.app_state().manager.runner(episode_id)
    while (await next_event(subscription, EpisodeStateEvent)).state != "paused":
        pass
    subscription.close()
    steps_when_paused = runner.totals.step_count
    assert (await server.get(episode_id))["state"] == "paused"
    assert not lab.robots[0].moving
    assert runner.totals.step_count == steps_when_paused
    resumed = await server.control(episode_id, "resume")
    assert resumed["state"] in ("running", "paused")
    done = await server.wait_ended(episode_id)
    assert done["state"] == "timed_out"
    assert done["skill_seconds"] == 30.0
    assert done["step_count"] > steps_when_paused


async def test_mark_success_ends_the_episode(server: LiveServer, lab: Lab) -> None:
    lab.time_scale = 1.0
    created = await server.create(backend="fakebot")
    await _wait_moving(lab)
    done = await server.control(created["id"], "success")
    assert done["state"] == "succeeded" and done["success"] is True
    assert not lab.robots[0].moving


async def test_control_of_finished_episode_is_409_and_unknown_is_404(
    server: LiveServer, lab: Lab
) -> None:
    lab.goal_after = 1
    created = await server.create()
    await server.wait_ended(created["id"])
    for action in ("pause", "resume", "success"):
        await server.control(created["id"], action, expect=409)
    assert (await server.control(created["id"], "stop"))["state"] == "succeeded"
    await server.control("nope", "stop", expect=404)
    missing = await server.client.get("/api/episodes/nope")
    assert missing.status_code == 404
    assert "nope" in missing.json()["detail"]


async def test_budget_is_executed_skill_time(server: LiveServer, lab: Lab) -> None:
    created = await server.create(budget_s=10.0)
    done = await server.wait_ended(created["id"])
    assert done["state"] == "timed_out"
    # Walk Small is 3 s: 3 + 3 + 3 + the last one cut to the 1 s left
    assert [s["skill_seconds"] for s in done["steps"]] == [3.0, 3.0, 3.0, 1.0]
    assert done["skill_seconds"] == 10.0
    assert done["wall_seconds"] < 10.0


async def test_repeated_parse_failures_fail_the_episode_with_the_reason(
    server: LiveServer, lab: Lab
) -> None:
    lab.script = [walk(), garbled()]
    created = await server.create()
    done = await server.wait_ended(created["id"])
    assert done["state"] == "failed"
    assert "3 failed decisions in a row" in done["end_reason"]
    assert "reply not parseable" in done["end_reason"]
    assert [s["skill"] for s in done["steps"]] == ["Walk", None, None, None]
    step = (await server.client.get(f"/api/episodes/{created['id']}/steps/1")).json()
    assert step["raw_reply"] == ["???", "???"]
    assert [c["attempt"] for c in step["model_calls"]] == [0, 1]


async def test_robot_error_fails_episode_and_robot_is_left_still(
    server: LiveServer, lab: Lab
) -> None:
    lab.fail_after = 2
    created = await server.create()
    done = await server.wait_ended(created["id"])
    assert done["state"] == "failed"
    assert done["end_reason"] == "robot: fake link lost"
    # Two skills ran; the third was cut short by the fault and is recorded with the reason.
    assert len(done["steps"]) == 3
    assert "fake link lost" in (done["steps"][-1]["error"] or "")
    robot = lab.robots[0]
    assert robot.stops and not robot.moving and not robot.connected


async def test_override_mode_approve_replace_skip(server: LiveServer, lab: Lab) -> None:
    subscription = server.app_state().bus.subscribe()
    created = await server.create(override=True, budget_s=100.0)
    episode_id = created["id"]
    choices = [
        {"action": "approve"},
        {"action": "replace", "skill": "Crawl", "magnitude": "Large"},
        {"action": "skip"},
    ]
    for index, choice in enumerate(choices):
        request = await next_event(subscription, ApprovalRequestEvent)
        assert (request.step, request.skill, request.magnitude) == (index, "Walk", "Small")
        shown = await server.get(episode_id)
        assert shown["pending"]["skill"] == "Walk"
        response = await server.client.post(
            f"/api/episodes/{episode_id}/decision", json=choice, headers=server.auth
        )
        assert response.status_code == 200, response.text
        recorded = await next_event(subscription, StepRecordedEvent)
        assert recorded.step == index
    await next_event(subscription, ApprovalRequestEvent)
    bad = await server.client.post(
        f"/api/episodes/{episode_id}/decision", json={"action": "replace"}, headers=server.auth
    )
    assert bad.status_code == 422
    await server.control(episode_id, "stop")
    no_pending = await server.client.post(
        f"/api/episodes/{episode_id}/decision", json={"action": "skip"}, headers=server.auth
    )
    assert no_pending.status_code == 409
    detail = await server.get(episode_id)
    sources = [(s["source"], s["skill"], s["magnitude"]) for s in detail["steps"]]
    assert sources == [
        ("approved", "Walk", "Small"),
        ("replaced", "Crawl", "Large"),
        ("skipped", None, None),
    ]
    assert detail["steps"][1]["proposed_skill"] == "Walk"
    subscription.close()


async def test_second_episode_on_busy_robot_is_409(server: LiveServer, lab: Lab) -> None:
    lab.time_scale = 1.0
    first = await server.create(backend="fakebot")
    busy = await server.client.post(
        "/api/episodes", json={"backend": "fakebot"}, headers=server.auth
    )
    assert busy.status_code == 409
    assert first["id"] in busy.json()["detail"]
    await server.control(first["id"], "stop")
    again = await server.create(backend="fakebot")
    await server.control(again["id"], "stop")


async def test_simulated_episodes_are_capped(server: LiveServer, lab: Lab) -> None:
    lab.time_scale = 1.0
    cap = server.settings.runner.max_sim_episodes
    ids = [(await server.create())["id"] for _ in range(cap)]
    over = await server.client.post("/api/episodes", json={}, headers=server.auth)
    assert over.status_code == 409
    for episode_id in ids:
        await server.control(episode_id, "stop")


async def test_token_is_required_to_create_and_control(server: LiveServer) -> None:
    response = await server.client.post("/api/episodes", json={})
    assert response.status_code == 401
    assert response.headers["www-authenticate"] == "Bearer"
    wrong = await server.client.post(
        "/api/episodes", json={}, headers={"Authorization": "Bearer wrong"}
    )
    assert wrong.status_code == 401
    assert (await server.client.post("/api/episodes/x/stop")).status_code == 401
    assert (await server.client.get("/api/episodes")).status_code == 200


async def test_validation_errors_are_422_with_a_reason(server: LiveServer) -> None:
    cases = [
        ({"budget_s": "10"}, "budget_s"),
        ({"budget_s": -1}, "budget_s"),
        ({"seed": 1.5}, "seed"),
        ({"realtime": "yes"}, "realtime"),
        ({"colour": "red"}, "colour"),
        ({"backend": "hovercraft"}, "backend"),
        ({"method": "telepathy"}, "method"),
        ({"backend": "sim", "course": "mars"}, "course"),
        ({"method": "vlm-pc"}, "model"),
        ({"method": "vlm-pc", "model": "nonsense"}, "model"),
        ({"skill_table": "/etc/passwd"}, "skill_table"),
    ]
    for body, field in cases:
        response = await server.client.post("/api/episodes", json=body, headers=server.auth)
        assert response.status_code == 422, (body, response.text)
        detail = response.json()["detail"]
        assert any(field in [str(p) for p in d["loc"]] for d in detail), (body, detail)
        assert all(d["msg"] for d in detail)
