"""The driver against the emulator on loopback: skills, stop, cancellation, limits, faults."""

from __future__ import annotations

import asyncio
import logging
import math
import socket
import struct
import threading
import time

import pytest

from planner.skills import load_skill_table
from robot_driver.errors import LinkLostError, NotConnectedError
from robot_driver.go1.codec import HighCmd, Mode
from robot_driver.go1.driver import EstopActiveError, Go1Driver
from robot_driver.go1.emulator import DEFAULT_BODY_HEIGHT, FaultInjection, Go1Emulator
from tests.go1.conftest import loopback_settings, wait_until
from vlmpc_types import Magnitude, Skill

TABLE = load_skill_table("paper")
#: The issue's bound for stop reaching the robot.
STOP_LATENCY = 0.05


def still(cmd: HighCmd) -> bool:
    return cmd.mode == Mode.WALK and cmd.velocity == (0.0, 0.0) and cmd.yaw_speed == 0.0


def walking(cmd: HighCmd) -> bool:
    return cmd.mode == Mode.WALK and cmd.velocity[0] > 0.0


async def test_walk_small_moves_about_point_four_metres_per_second_for_three_seconds(
    driver: Go1Driver, emulator: Go1Emulator
) -> None:
    command = TABLE.command(Skill.WALK, Magnitude.SMALL)
    result = await driver.execute(command)
    assert result.applied == command and result.clamped == ()
    assert not result.stopped and result.moved
    assert result.seconds == pytest.approx(3.0, abs=0.1)
    assert result.pose_before is not None and result.pose_after is not None
    travelled = result.pose_before.distance_to(result.pose_after)
    assert travelled == pytest.approx(0.4 * 3.0, rel=0.1)
    assert math.hypot(emulator.body.x, emulator.body.y) == pytest.approx(1.2, rel=0.1)
    health = driver.health()
    assert 300 <= health.send_rate_hz <= 600
    assert health.receive_rate_hz > 200 and health.crc_errors == 0
    assert health.scrambled_crc == health.received
    # after the skill: standing still at the kept body height
    after = await emulator.wait_for_command(still, within=1.0)
    assert after.cmd.body_height == 0.0


async def test_turn_left_small_changes_yaw_as_the_table_says(driver: Go1Driver) -> None:
    command = TABLE.command(Skill.LEFT, Magnitude.SMALL)
    result = await driver.execute(command)
    assert result.pose_before is not None and result.pose_after is not None
    turned = result.pose_before.yaw_change_to(result.pose_after)
    assert turned == pytest.approx(command.yaw_speed * command.duration, rel=0.1)
    assert result.pose_before.distance_to(result.pose_after) < 0.05


async def test_right_turns_the_other_way(driver: Go1Driver) -> None:
    command = TABLE.command(Skill.RIGHT, Magnitude.SMALL).with_changes(duration=1.0)
    result = await driver.execute(command)
    assert result.pose_before is not None and result.pose_after is not None
    assert result.pose_before.yaw_change_to(result.pose_after) == pytest.approx(-0.3, rel=0.15)


async def test_stop_reaches_the_emulator_within_50_ms(
    driver: Go1Driver, emulator: Go1Emulator
) -> None:
    task = asyncio.create_task(driver.execute(TABLE.command(Skill.WALK, Magnitude.LARGE)))
    await emulator.wait_for_command(walking, within=2.0)
    stopped_seen = asyncio.create_task(emulator.wait_for_command(still, within=2.0))
    await asyncio.sleep(0)  # let the waiter register before the stop goes out
    t0 = time.monotonic()
    await driver.stop()
    seen = await stopped_seen
    assert seen.at - t0 < STOP_LATENCY
    result = await asyncio.wait_for(task, 1.0)
    assert result.stopped and result.seconds < 1.0


async def test_cancelling_execute_stops_the_robot_at_once(
    driver: Go1Driver, emulator: Go1Emulator
) -> None:
    task = asyncio.create_task(driver.execute(TABLE.command(Skill.WALK, Magnitude.LARGE)))
    await emulator.wait_for_command(walking, within=2.0)
    stopped_seen = asyncio.create_task(emulator.wait_for_command(still, within=2.0))
    await asyncio.sleep(0)
    t0 = time.monotonic()
    task.cancel()
    with pytest.raises(asyncio.CancelledError):
        await task
    assert (await stopped_seen).at - t0 < STOP_LATENCY
    assert not driver.moving


async def test_unfed_drive_trips_the_watchdog(driver: Go1Driver, emulator: Go1Emulator) -> None:
    await driver.drive(TABLE.command(Skill.WALK, Magnitude.SMALL))
    started = (await emulator.wait_for_command(walking, within=1.0)).at
    stopped = await emulator.wait_for_command(still, within=2.0)
    feed_timeout = driver.settings.feed_timeout
    assert feed_timeout * 0.9 <= stopped.at - started <= feed_timeout + 0.5
    await wait_until(lambda: driver.health().watchdog_trips > 0, 1.0, "trip reported")
    health = driver.health()
    assert health.watchdog_trips == 1 and health.last_trip == "command not fed"


async def test_fed_drive_keeps_going_until_stopped(
    driver: Go1Driver, emulator: Go1Emulator
) -> None:
    await driver.drive(TABLE.command(Skill.WALK, Magnitude.SMALL))
    deadline = time.monotonic() + 3 * driver.settings.feed_timeout
    while time.monotonic() < deadline:
        driver.feed()
        await emulator.wait_for_command(lambda c: True, within=1.0)
    assert driver.moving and walking(emulator.history[-1].cmd)
    await driver.stop()
    assert driver.health().watchdog_trips == 0


async def test_silent_state_stream_stops_the_skill_and_raises_link_lost(
    driver: Go1Driver, emulator: Go1Emulator
) -> None:
    task = asyncio.create_task(driver.execute(TABLE.command(Skill.WALK, Magnitude.LARGE)))
    await emulator.wait_for_command(walking, within=2.0)
    await emulator.close()
    with pytest.raises(LinkLostError):
        await asyncio.wait_for(task, driver.settings.state_timeout + 1.2)
    assert not driver.moving
    assert driver.health().last_trip == "state stream silent"


async def test_limits_clamp_and_log_once_per_skill(
    driver: Go1Driver, emulator: Go1Emulator, caplog: pytest.LogCaptureFixture
) -> None:
    crawl = TABLE.command(Skill.CRAWL, Magnitude.SMALL).with_changes(duration=0.5)
    with caplog.at_level(logging.WARNING, logger="robot_driver.go1.driver"):
        result = await driver.execute(crawl)
    assert result.clamped == ("body_height",)
    assert result.applied.body_height == pytest.approx(-0.13)
    assert [r for r in caplog.records if "clamped" in r.message] and len(caplog.records) == 1
    # the kept posture: zero velocity at the lowered height
    kept = await emulator.wait_for_command(still, within=1.0)
    assert kept.cmd.body_height == pytest.approx(-0.13)
    assert emulator.body.body_height == pytest.approx(DEFAULT_BODY_HEIGHT - 0.13, abs=0.02)

    climb = TABLE.command(Skill.CLIMB, Magnitude.SMALL).with_changes(duration=0.2)
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="robot_driver.go1.driver"):
        result = await driver.execute(climb)
    assert result.clamped == ("vx",) and result.applied.vx == pytest.approx(0.25)
    assert len(caplog.records) == 1


async def test_corrupted_and_dropped_states_are_counted_and_control_continues() -> None:
    faults = FaultInjection(drop_rate=0.1, corrupt_rate=0.1, seed=7)
    async with Go1Emulator(port=0, faults=faults) as emu:
        async with Go1Driver(loopback_settings(emu.address[1])) as drv:
            result = await drv.execute(TABLE.command(Skill.WALK, Magnitude.SMALL))
            health = drv.health()
        assert result.pose_before is not None and result.pose_after is not None
        assert result.pose_before.distance_to(result.pose_after) == pytest.approx(1.2, rel=0.1)
        corrupted, dropped = emu.counts["tx_corrupted"], emu.counts["tx_dropped"]
        total = corrupted + dropped + emu.counts["tx_ok"]
        assert 0.15 <= (corrupted + dropped) / total <= 0.25
        assert abs(health.crc_errors - corrupted) <= 2
        assert health.watchdog_trips == 0


async def test_estop_sends_damping_and_blocks_motion(
    driver: Go1Driver, emulator: Go1Emulator
) -> None:
    await driver.estop()
    await emulator.wait_for_command(lambda c: c.mode == Mode.DAMPING, within=STOP_LATENCY * 4)
    with pytest.raises(EstopActiveError):
        await driver.execute(TABLE.command(Skill.WALK, Magnitude.SMALL))
    await driver.release_estop()
    await emulator.wait_for_command(lambda c: c.mode == Mode.IDLE, within=1.0)
    assert not driver.estopped


async def test_stop_is_safe_before_connect_and_after_close(emulator: Go1Emulator) -> None:
    drv = Go1Driver(loopback_settings(emulator.address[1]))
    await drv.stop()
    await drv.estop()
    await drv.release_estop()
    with pytest.raises(NotConnectedError):
        await drv.execute(TABLE.command(Skill.WALK, Magnitude.SMALL))
    await drv.connect()
    await drv.close()
    await drv.close()
    await drv.stop()
    assert emulator.last_command is not None and emulator.last_command.cmd.velocity == (0.0, 0.0)


async def test_close_leaves_the_robot_still(emulator: Go1Emulator) -> None:
    drv = Go1Driver(loopback_settings(emulator.address[1]))
    await drv.connect()
    await drv.drive(TABLE.command(Skill.WALK, Magnitude.SMALL))
    await emulator.wait_for_command(walking, within=1.0)
    await drv.close()
    # The still packets close sent may still be in the socket when it returns (a loaded box
    # once read the walking one last): checked and waited for without yielding in between.
    assert emulator.last_command is not None
    if not still(emulator.last_command.cmd):
        await emulator.wait_for_command(still, within=1.0)
    assert still(emulator.last_command.cmd)


async def test_connect_to_a_silent_address_fails_with_link_lost() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:
        silent.bind(("127.0.0.1", 0))
        drv = Go1Driver(loopback_settings(silent.getsockname()[1], connect_timeout=0.3))
        with pytest.raises(LinkLostError):
            await drv.connect()
        assert not drv.connected
        await drv.close()


async def test_states_from_a_foreign_sender_are_ignored(
    driver: Go1Driver, emulator: Go1Emulator
) -> None:
    from robot_driver.go1.codec import HighState, encode_high_state

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:
        stranger.bind(("127.0.0.1", 0))
        stranger.sendto(
            encode_high_state(HighState(position=(99.0, 0.0, 0.0))), driver.link.local_address
        )
        await driver.link.wait_state(within=1.0)
        await driver.link.wait_state(within=1.0)
    assert driver.health().foreign_packets == 1
    pose = driver.pose()
    assert pose is not None and pose.x < 1.0


def _stall_event_loop(seconds: float) -> None:
    """Block the calling event loop on purpose: the failure the heartbeat exists for."""
    time.sleep(seconds)


async def test_stalled_service_loop_stops_the_robot_from_the_link_process() -> None:
    """This test's event loop is the service; the emulator runs in a thread of its own."""
    ready = threading.Event()
    parts: dict[str, object] = {}

    def serve() -> None:
        async def main() -> None:
            async with Go1Emulator(port=0) as emu:
                done = asyncio.Event()
                parts.update(emu=emu, loop=asyncio.get_running_loop(), done=done)
                ready.set()
                await done.wait()

        asyncio.run(main())

    thread = threading.Thread(target=serve)
    thread.start()
    assert ready.wait(5.0)
    emu = parts["emu"]
    loop = parts["loop"]
    assert isinstance(emu, Go1Emulator) and isinstance(loop, asyncio.AbstractEventLoop)
    try:
        settings = loopback_settings(emu.address[1], feed_timeout=10.0, heartbeat_timeout=0.1)
        async with Go1Driver(settings) as drv:
            await drv.drive(TABLE.command(Skill.WALK, Magnitude.SMALL))
            future = asyncio.run_coroutine_threadsafe(emu.wait_for_command(walking, 1.0), loop)
            await asyncio.wrap_future(future)
            t0 = time.monotonic()
            _stall_event_loop(1.0)
            t1 = time.monotonic()
            after = [r for r in tuple(emu.history) if t0 < r.at < t1]
            first = next((i for i, r in enumerate(after) if still(r.cmd)), None)
            assert first is not None, "no stop reached the robot while the loop was stalled"
            # The last heartbeat left before t0: the link stops the robot within its timeout
            # (+ one sender period and scheduling on a loaded box: the emulator is a thread at
            # normal priority in this test's process, so its arrival stamps run late under
            # load; CI measured 158 ms once with a 0.1 s heartbeat).
            assert after[first].at - t0 <= settings.heartbeat_timeout + 0.1
            kept = after[first:]
            assert all(still(r.cmd) for r in kept), "motion resumed during the stall"
            assert len(kept) >= 0.5 * settings.rate_hz * (t1 - after[first].at)
            await wait_until(lambda: drv.health().watchdog_trips > 0, 1.0, "trip reported")
            assert drv.health().last_trip == "service heartbeat lost"
    finally:
        done = parts["done"]
        assert isinstance(done, asyncio.Event)
        loop.call_soon_threadsafe(done.set)
        await asyncio.to_thread(thread.join, 5.0)


async def test_binding_decodes_the_emulators_highstate_field_by_field(
    emulator: Go1Emulator,
) -> None:
    from unitree_legged_sdk import robot_interface as sdk

    from tests.go1.peer import binding_state_fields, binding_udp, new_cmd, our_state_fields

    udp = binding_udp(emulator.address[1])
    cmd = new_cmd(udp)
    cmd.mode, cmd.gaitType, cmd.velocity, cmd.yawSpeed = 2, 1, [0.5, 0.0], 0.2
    for _ in range(3):
        udp.SetSend(cmd)
        udp.Send()
        emulator.state_sent.clear()
        await asyncio.wait_for(emulator.state_sent.wait(), 1.0)
    assert emulator.last_command is not None and emulator.last_command.cmd.mode == Mode.WALK
    assert udp.Recv() >= 0
    got = sdk.HighState()
    udp.GetRecv(got)
    sent = emulator.last_state
    assert sent is not None and sent.gait_type == 1 and sent.velocity[0] > 0.0
    theirs = binding_state_fields(got)
    for name, value in our_state_fields(sent).items():
        assert _f32(theirs[name]) == _f32(value), name


def _f32(value: object) -> object:
    """Round floats (nested) to float32 as they travel on the wire."""
    if isinstance(value, float):
        return struct.unpack("<f", struct.pack("<f", value))[0]
    if isinstance(value, tuple):
        return tuple(_f32(v) for v in value)
    return value
