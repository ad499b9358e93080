"""Model-server faults: down, slow past the timeout, 429 storms, 500s, garbage and empty
replies, a reply cut mid-stream. Each kind first fails one step (recorded without motion, with
the reason), the next reply is good (the episode continues and moves), then the fault persists:
`max_consecutive_failures` (3) failed decisions in a row end the episode as failed, naming the
last reason. The robot is still afterwards and never moved on a failed decision."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from tests.planner.fake_vlm import FakeVlmServer, Scripted
from tests.server.harness import LiveServer

GOOD = "The path ahead is clear, I will walk forward.\nyes Walk Small"


@dataclass(frozen=True)
class Fault:
    answer: Scripted
    #: requests one failed decision uses (a parse failure is re-asked once)
    per_step: int
    #: words the recorded reason must contain
    reason: str


FAULTS = {
    "slow": Fault(Scripted(GOOD, delay_s=3.0), 1, "timeout"),
    "http_429": Fault(Scripted(None, status=429, headers={"retry-after-ms": "1"}), 1, "429"),
    "http_500": Fault(Scripted(None, status=500, error="boom"), 1, "500"),
    "garbage": Fault(Scripted(GOOD, mode="garbage"), 1, "model"),
    "empty": Fault(Scripted(""), 2, "re-ask"),
    "cut": Fault(Scripted(GOOD, mode="cut"), 1, "model"),
}


async def run_faulty_episode(server: LiveServer, spec: str) -> dict:
    created = await server.create(backend="fake", method="vlm-pc", model=spec, seed=1)
    return await server.wait_ended(created["id"], within=60)


def check_failed_safely(server: LiveServer, done: dict, moving_steps: int) -> None:
    robot = server.lab.robots[-1]
    assert done["state"] == "failed", done["end_reason"]
    assert "3 failed decisions in a row" in done["end_reason"]
    assert robot.moving is False and robot.stops, "the robot was left moving"
    assert len(robot.executed) == moving_steps
    assert [s["index"] for s in done["steps"]] == list(range(len(done["steps"])))


@pytest.mark.parametrize("kind", sorted(FAULTS))
async def test_model_fault_is_recorded_then_survived_then_fails_the_episode(
    fault_server: LiveServer, model_server: FakeVlmServer, kind: str
) -> None:
    fault = FAULTS[kind]
    model_server.push(*[fault.answer] * fault.per_step, GOOD)
    model_server.default = fault.answer
    done = await run_faulty_episode(fault_server, model_server.spec())
    check_failed_safely(fault_server, done, moving_steps=1)
    steps = done["steps"]
    assert len(steps) == 5, [(s["skill"], s["error"]) for s in steps]
    assert steps[1]["skill"] == "Walk" and steps[1]["error"] is None
    for step in (steps[0], *steps[2:]):
        assert step["skill"] is None and step["applied"] is None
        assert fault.reason in step["error"], step["error"]
    assert fault.reason in done["end_reason"]


async def test_model_server_down_fails_the_episode_with_the_reason(
    fault_server: LiveServer, model_server: FakeVlmServer
) -> None:
    model_server.stop()
    done = await run_faulty_episode(fault_server, model_server.spec())
    check_failed_safely(fault_server, done, moving_steps=0)
    assert len(done["steps"]) == 3
    assert all("cannot reach" in s["error"] for s in done["steps"])


async def test_429_storm_is_retried_by_the_sdk_and_gets_through(
    tmp_path, model_server: FakeVlmServer
) -> None:
    """With retries on, a burst of 429s shorter than the retries costs no failed decision."""
    from tests.faults.conftest import fault_settings
    from tests.server.harness import live_server

    storm = Scripted(None, status=429, headers={"retry-after-ms": "1"})
    model_server.push(storm, storm, GOOD, GOOD)
    model_server.default = Scripted(None, status=401, error="key revoked")
    async with live_server(fault_settings(tmp_path, max_retries=2)) as server:
        done = await run_faulty_episode(server, model_server.spec())
    assert done["state"] == "failed" and "auth" in done["end_reason"], done["end_reason"]
    assert [s["skill"] for s in done["steps"]] == ["Walk", "Walk"]
    assert all(s["error"] is None for s in done["steps"])
    assert len(model_server.requests) == 5
