"""The link process on loopback: one controller at a time, stale commands, the death of either
side, the safe stance, and Unitree's binding against every packet kind the process sends."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from planner.skills import load_skill_table
from robot_driver.errors import LinkBusyError, LinkLostError, NotConnectedError, RobotError
from robot_driver.go1.codec import (
    HighCmd,
    HighState,
    Mode,
    decode_high_cmd,
    decode_high_state,
    encode_high_state,
)
from robot_driver.go1.driver import Go1Driver, motion_cmd
from robot_driver.go1.emulator import Go1Emulator
from robot_driver.go1.frames import motion_frame
from robot_driver.go1.link import Go1Link
from robot_driver.go1.link_process import link_pid
from robot_driver.go1.settings import Go1Settings
from tests.go1.conftest import loopback_settings, wait_until
from vlmpc_types import Magnitude, Skill

TABLE = load_skill_table("paper")
WALK = TABLE.command(Skill.WALK, Magnitude.LARGE)
#: The issue's bound: after the service dies the robot gets zero velocity within 100 ms. The
#: link stops at once on a closed socket; the allowance is scheduling on a loaded 2-core box.
SERVICE_DEATH_STOP = 0.1
SCHEDULING = 0.025


def still(cmd: object) -> bool:
    return getattr(cmd, "velocity", None) == (0.0, 0.0) and getattr(cmd, "yaw_speed", 1) == 0.0


def walking(cmd: object) -> bool:
    return getattr(cmd, "mode", None) == Mode.WALK and getattr(cmd, "velocity", (0,))[0] > 0


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


async def test_a_second_controller_is_refused_while_the_first_lives(
    emulator: Go1Emulator,
) -> None:
    # a linger well beyond any stall of this process, so the third attaches to the same one
    settings = loopback_settings(emulator.address[1], link_linger=30.0)
    async with Go1Driver(settings) as first:
        second = Go1Driver(settings)
        with pytest.raises(LinkBusyError, match="held by another live service"):
            await second.connect()
        assert not second.connected
        # the holder is unaffected
        await first.drive(WALK)
        await emulator.wait_for_command(walking, within=1.0)
        await first.stop()
    # released in order: the next controller gets the same (lingering) process
    async with Go1Driver(settings) as third:
        assert third.link.pid == first.link.pid
    pid = third.link.pid
    assert pid is not None
    os.kill(pid, signal.SIGTERM)  # not left for 30 s


async def test_a_command_with_a_stale_heartbeat_is_refused(
    driver: Go1Driver, emulator: Go1Emulator
) -> None:
    late = time.monotonic() - driver.settings.heartbeat_timeout - 0.5
    driver.link._write(motion_frame(late, motion_cmd(WALK), late + 10.0, False))
    await driver.link.period_errors()  # a round trip: the link has handled the frame before it
    await wait_until(lambda: driver.health().stale_commands == 1, 1.0, "stale command counted")
    seen = [await emulator.wait_for_command(lambda c: True, within=1.0) for _ in range(20)]
    assert not any(walking(r.cmd) for r in seen)
    assert emulator.last_command is not None and still(emulator.last_command.cmd)


async def test_an_observer_watches_the_full_state_next_to_the_controller(
    emulator: Go1Emulator,
) -> None:
    settings = loopback_settings(emulator.address[1])
    async with Go1Driver(settings) as driver:
        watcher = Go1Link(settings)
        await watcher.open(observe=True)
        try:
            assert watcher.pid == driver.link.pid
            await driver.drive(WALK)
            await emulator.wait_for_command(walking, within=1.0)
            state = await watcher.wait_state(within=1.0)
            # every field the robot reports, BMS and IMU included
            last = emulator.last_state
            assert last is not None
            sent = decode_high_state(encode_high_state(last))[0]  # as float32 on the wire
            assert state.bms == sent.bms and state.motors == sent.motors
            assert state.foot_force == sent.foot_force and state.mode == Mode.WALK
            assert state.imu.quaternion == pytest.approx(sent.imu.quaternion, abs=0.05)
            await wait_until(lambda: watcher.health().send_rate_hz > 100, 2.0, "health")
            with pytest.raises(NotConnectedError, match="cannot command"):
                watcher.set_idle(HighCmd())
            assert driver.moving and driver.connected  # the controller is undisturbed
            await driver.stop()
        finally:
            await watcher.close()
        assert driver.connected


async def test_the_link_process_clamps_what_the_service_did_not(
    driver: Go1Driver, emulator: Go1Emulator
) -> None:
    # a buggy service skipping the driver's clamp: trot vx 5 m/s, yaw 9 rad/s, height -0.3 m
    wild = HighCmd(mode=Mode.WALK, gait_type=1, body_height=-0.3, velocity=(5.0, -3.0), yaw_speed=9)
    driver.link._write(motion_frame(time.monotonic(), wild, time.monotonic() + 1.0, False))
    seen = await emulator.wait_for_command(lambda c: c.velocity[0] > 0, within=2.0)
    assert seen.cmd.velocity == (1.5, -1.0) and seen.cmd.yaw_speed == 4.0
    assert seen.cmd.body_height == pytest.approx(-0.13)
    await driver.stop()


async def test_kill_9_of_the_link_process_is_noticed_at_once(emulator: Go1Emulator) -> None:
    async with Go1Driver(loopback_settings(emulator.address[1])) as driver:
        faults: asyncio.Queue[tuple[float, RobotError]] = asyncio.Queue()
        driver.add_fault_listener(lambda e: faults.put_nowait((time.monotonic(), e)))
        task = asyncio.create_task(driver.execute(WALK))
        await emulator.wait_for_command(walking, within=2.0)
        pid = driver.link.pid
        assert pid is not None and pid != os.getpid()
        t0 = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        noticed, error = await asyncio.wait_for(faults.get(), 1.0)
        assert noticed - t0 < 0.1
        assert isinstance(error, LinkLostError)
        assert f"pid {pid}" in str(error) and "may still be moving" in str(error)
        with pytest.raises(LinkLostError):
            await asyncio.wait_for(task, 1.0)
        assert not driver.connected and not driver.moving
        with pytest.raises(LinkLostError):
            await driver.execute(WALK)
        await driver.stop()  # still safe


SERVICE = """
import asyncio, sys
from robot_driver.go1.driver import Go1Driver
from robot_driver.go1.settings import Go1Settings
from vlmpc_types import Gait, Magnitude, Skill, SkillCommand

async def main():
    async with Go1Driver(Go1Settings.model_validate_json(sys.argv[1])) as driver:
        walk = SkillCommand(Skill.WALK, Magnitude.LARGE, 0.6, 0.0, 0.0, Gait.TROT, 0.0, 60.0)
        task = asyncio.create_task(driver.execute(walk))
        print(driver.link.pid, flush=True)
        await task

asyncio.run(main())
"""


@pytest.fixture
def service_settings(emulator: Go1Emulator) -> Go1Settings:
    return loopback_settings(
        emulator.address[1], heartbeat_timeout=0.1, stance_after=0.5, link_exit_after=1.0
    )


@pytest.fixture
def service(service_settings: Go1Settings) -> Iterator[subprocess.Popen[str]]:
    """A minimal service: a process that walks the robot through Go1Driver."""
    proc = subprocess.Popen(
        [sys.executable, "-c", SERVICE, service_settings.model_dump_json()],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(10)
        assert proc.stdout is not None and proc.stderr is not None
        proc.stdout.close()
        proc.stderr.close()


async def test_kill_9_of_the_service_stops_the_robot_lowers_it_and_the_link_exits(
    emulator: Go1Emulator, service: subprocess.Popen[str], service_settings: Go1Settings
) -> None:
    assert service.stdout is not None and service.stderr is not None
    line = await asyncio.to_thread(service.stdout.readline)
    if not line:
        raise AssertionError("the service did not start:\n" + service.stderr.read())
    link = int(line)
    await emulator.wait_for_command(walking, within=10.0)
    t0 = time.monotonic()
    service.send_signal(signal.SIGKILL)
    first = await emulator.wait_for_command(still, within=1.0)
    assert first.at - t0 < SERVICE_DEATH_STOP + SCHEDULING
    assert alive(link), "the link process died with the service"
    lowered = await emulator.wait_for_command(lambda c: c.mode == Mode.STAND_DOWN, within=2.0)
    assert lowered.at - t0 == pytest.approx(service_settings.stance_after, abs=0.25)
    kept = [r for r in tuple(emulator.history) if first.at <= r.at <= lowered.at]
    assert all(still(r.cmd) for r in kept), "motion after the service died"
    span = lowered.at - first.at
    assert len(kept) >= 0.5 * service_settings.rate_hz * span, "the stop was not kept streaming"
    # no controller came back: the process exits on its own
    await wait_until(lambda: not alive(link), 5.0, "link process exit")
    assert link_pid(Path(str(service_settings.link_socket))) is not None


async def test_a_new_controller_stands_a_lowered_robot_up_first(emulator: Go1Emulator) -> None:
    settings = loopback_settings(emulator.address[1], stance_after=0.2)
    lost = Go1Driver(settings)
    await lost.connect()
    pid = lost.link.pid
    # the controller vanishes without RELEASE, as a killed service does
    assert lost.link._transport is not None
    lost.link._transport.abort()
    await emulator.wait_for_command(lambda c: c.mode == Mode.STAND_DOWN, within=2.0)
    async with Go1Driver(settings) as driver:
        assert driver.link.pid == pid
        up = [r for r in tuple(emulator.history) if r.cmd.mode == Mode.STAND_UP]
        assert up, "not stood up before the new controller got the robot"
        result = await driver.execute(
            TABLE.command(Skill.WALK, Magnitude.SMALL).with_changes(duration=0.3)
        )
        assert result.moved
    await lost.close()


class _PlainRobot:
    """A bare UDP peer answering every command with a HighState; keeps every packet raw."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.packets: set[bytes] = set()
        self._state = encode_high_state(HighState())
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        return int(self.sock.getsockname()[1])

    def _serve(self) -> None:
        while not self._done.is_set():
            try:
                data, addr = self.sock.recvfrom(4096)
            except TimeoutError:
                continue
            self.packets.add(data)
            self.sock.sendto(self._state, addr)

    def saw(self, mode: int) -> bool:
        return any(decode_high_cmd(p)[0].mode == mode for p in tuple(self.packets))

    def close(self) -> None:
        self._done.set()
        self._thread.join(5.0)
        self.sock.close()


async def test_the_binding_produces_every_packet_the_link_process_sends() -> None:
    from tests.go1.peer import binding_udp, fill_binding_cmd, loopback_socket, new_cmd

    robot = _PlainRobot()
    try:
        settings = loopback_settings(robot.port, stance_after=0.2)
        async with Go1Driver(settings) as driver:
            for skill in (Skill.WALK, Skill.CRAWL, Skill.CLIMB, Skill.LEFT, Skill.BACKWARD):
                command = TABLE.command(skill, Magnitude.SMALL).with_changes(duration=0.05)
                await driver.execute(command)
            await driver.estop()
            await driver.release_estop()
        # a lost controller: stand down; the next one: stand up
        lost = Go1Driver(settings)
        await lost.connect()
        assert lost.link._transport is not None
        lost.link._transport.abort()
        await wait_until(lambda: robot.saw(Mode.STAND_DOWN), 2.0, "stand down")
        async with Go1Driver(settings):
            pass
        await lost.close()
    finally:
        robot.close()
    modes = {decode_high_cmd(p)[0].mode for p in robot.packets}
    assert {Mode.IDLE, Mode.WALK, Mode.DAMPING, Mode.STAND_DOWN, Mode.STAND_UP} <= modes
    with loopback_socket() as sink:
        udp = binding_udp(sink.getsockname()[1])
        cmd = new_cmd(udp)
        for packet in robot.packets:
            ours, _ = decode_high_cmd(packet)
            fill_binding_cmd(cmd, ours)
            udp.SetSend(cmd)
            udp.Send()
            sent, _ = sink.recvfrom(4096)
            assert sent == packet, ours
