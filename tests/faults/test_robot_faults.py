"""Robot-link and camera faults on the real Go1 driver (real UDP, in-process emulator).

- UDP silence (the emulator is killed mid-skill): the driver's watchdog stops the robot and
  the episode fails with the reason; the step in flight is recorded.
- 20% corrupted state packets: dropped and counted, control goes on (the episode times out
  normally, the robot moved).
- Camera frames stop / go stale mid-episode: the next decision refuses the frame, the robot is
  stopped and the episode fails naming the camera.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from robot_driver.go1.emulator import FaultInjection, Go1Emulator
from server.events import SkillStartedEvent
from tests.faults.conftest import fault_settings
from tests.faults.rig import Go1Lab, backward
from tests.server.harness import LiveServer, live_server, next_event


@pytest.fixture
async def rig(tmp_path: Path) -> AsyncIterator[tuple[LiveServer, Go1Lab]]:
    lab = Go1Lab(script=[backward()])
    async with live_server(fault_settings(tmp_path / "data"), lab) as server:
        yield server, lab


async def start(server: LiveServer, lab: Go1Lab, emulator: Go1Emulator, **body: object) -> str:
    lab.emulator = emulator
    created = await server.create(backend="go1emu", method="scripted", **body)
    return str(created["id"])


async def test_udp_silence_mid_skill_trips_the_watchdog_and_fails_the_episode(
    rig: tuple[LiveServer, Go1Lab],
) -> None:
    server, lab = rig
    emulator = Go1Emulator(port=0)
    await emulator.start()
    subscription = server.app_state().bus.subscribe()
    try:
        episode_id = await start(server, lab, emulator)
        await next_event(subscription, SkillStartedEvent)
        await emulator.close()  # the robot goes silent
        done = await server.wait_ended(episode_id, within=20)
    finally:
        subscription.close()
        await emulator.close()
    robot = lab.go1_robots[-1]
    assert done["state"] == "failed"
    assert "robot:" in done["end_reason"] and "silent" in done["end_reason"]
    assert robot.driver.moving is False
    assert robot.driver.health().watchdog_trips >= 1
    steps = done["steps"]
    assert steps and steps[-1]["applied"] is not None and steps[-1]["skill_seconds"] < 1.5


async def test_corrupted_packets_are_dropped_and_counted_and_control_continues(
    rig: tuple[LiveServer, Go1Lab],
) -> None:
    server, lab = rig
    lab.link = {"state_timeout": 0.8}
    async with Go1Emulator(port=0, faults=FaultInjection(corrupt_rate=0.2, seed=5)) as emulator:
        episode_id = await start(server, lab, emulator, budget_s=3.0)
        done = await server.wait_ended(episode_id, within=20)
        counts = dict(emulator.counts)
    health = lab.go1_robots[-1].driver.health()
    assert done["state"] == "timed_out", done["end_reason"]
    assert done["skill_seconds"] == pytest.approx(3.0)
    assert len(done["steps"]) == 2 and all(s["error"] is None for s in done["steps"])
    assert done["steps"][-1]["pose_after"]["x"] < -0.3  # it backed off: control went on
    corrupted = counts["tx_corrupted"]
    assert 0.15 < corrupted / (corrupted + counts["tx_ok"]) < 0.25
    # Every damaged packet is refused: a flipped bit fails the CRC (or the header check).
    # The emulator keeps sending for a moment after the driver has closed its socket, so a few
    # damaged packets may never reach the driver; none may pass it.
    refused = health.crc_errors + health.short_packets + health.foreign_packets
    assert corrupted - 15 <= refused <= corrupted + 3
    assert health.watchdog_trips == 0


@pytest.mark.parametrize(("fault", "reason"), [("freeze", "old"), ("unplug", "unplugged")])
async def test_camera_fault_mid_episode_stops_the_robot_and_fails_the_episode(
    rig: tuple[LiveServer, Go1Lab], fault: str, reason: str
) -> None:
    server, lab = rig
    subscription = server.app_state().bus.subscribe()
    async with Go1Emulator(port=0) as emulator:
        try:
            episode_id = await start(server, lab, emulator)
            await next_event(subscription, SkillStartedEvent)
            getattr(lab.cameras[-1], fault)()
            done = await server.wait_ended(episode_id, within=20)
        finally:
            subscription.close()
        last = emulator.last_command
    assert done["state"] == "failed"
    assert "robot: pattern:" in done["end_reason"] and reason in done["end_reason"]
    (step,) = done["steps"]
    assert step["skill"] == "Backward"
    if fault == "unplug":
        # A lost camera cuts the skill in flight short; the step is recorded with the reason.
        assert reason in step["error"] and step["stopped"]
        assert step["wall_seconds"] < step["applied"]["duration"]
    else:
        # A frozen one is refused at the next observation, after the open-loop skill.
        assert step["error"] is None
    assert lab.go1_robots[-1].driver.moving is False
    assert last is not None and last.cmd.velocity == (0.0, 0.0) and last.cmd.yaw_speed == 0.0
