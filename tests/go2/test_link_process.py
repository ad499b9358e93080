"""The Go2's link process, each side killed under the other (real processes, real DDS on lo).

- kill -9 of the service during a Walk: the emulator gets StopMove (then zero Move) within
  100 ms, from the link process on its own.
- kill -9 of the link process during a skill: the skill ends at once with the reason, and the
  fault listeners hear of it.
- one controller per robot: a second service is refused; a watch-only observer gets states and
  may send nothing.

The service side of the first test is this module run as a program (`main()` below).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import sys
import time
from collections.abc import AsyncIterator
from pathlib import Path

import pytest
import pytest_asyncio

from robot_driver.errors import LinkBusyError, LinkLostError, NotConnectedError, RobotError
from robot_driver.go2.driver import Go2Driver
from robot_driver.go2.emulator import Go2Emulator, ReceivedRequest
from robot_driver.go2.idl import SportApi
from robot_driver.go2.link import Go2Link
from robot_driver.go2.settings import Go2Settings
from robot_driver.link.lock import LinkLock, LinkLockError
from robot_driver.link.process import link_pid
from tests.go2.dds_domains import free_domain
from vlmpc_types import Gait, Magnitude, Skill, SkillCommand

ROOT = Path(__file__).parents[2]
#: The issue's bound for zero velocity after the service dies.
STOP = 0.1
#: Scheduling allowance on a loaded 2-core box, as the Go1's test (tests/faults): the emulator's
#: own loop (this process) timestamps the request when it runs.
SCHEDULING = 0.025
START_TIMEOUT = 30.0


def walk(seconds: float, vx: float = 0.4) -> SkillCommand:
    return SkillCommand(
        skill=Skill.WALK,
        magnitude=Magnitude.SMALL,
        vx=vx,
        vy=0.0,
        yaw_speed=0.0,
        gait=Gait.TROT,
        body_height=0.0,
        duration=seconds,
    )


#: As tests/go1's loopback settings: a loaded 2-core box can stall an event loop for hundreds
#: of ms, so tests other than the heartbeat's own keep loose watchdog times.
LOOSE = {"heartbeat_timeout": 1.0, "state_timeout": 0.8, "connect_timeout": 10.0}


def settings_for(domain: int, tmp: Path, **overrides: float) -> Go2Settings:
    return Go2Settings(
        domain=domain,
        interface="lo",
        link_socket=str(tmp / "go2.sock"),
        link_linger=0.5,
        **overrides,
    )


async def stop_link(socket: Path, within: float = 10.0) -> None:
    """End the link process serving `socket` and wait until it has exited (its lock is free),
    so it cannot stream zero Moves into the next test that gets this DDS domain."""
    pid = link_pid(socket)
    if pid is None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGTERM)
    lock = LinkLock(socket)
    async with asyncio.timeout(within):
        while True:
            try:
                lock.take()
            except LinkLockError:
                await asyncio.sleep(0.02)  # polling the lock until the process is gone
                continue
            lock.release()
            return


def is_move(vx: float) -> object:
    def check(r: ReceivedRequest) -> bool:
        return r.api_id == SportApi.MOVE and json.loads(r.parameter)["x"] == vx

    return check


@pytest_asyncio.fixture
async def domain(tmp_path: Path) -> AsyncIterator[int]:
    """A DDS domain of this test's own; the test's link process is gone before it is free."""
    with free_domain() as d:
        try:
            yield d
        finally:
            await stop_link(tmp_path / "go2.sock")


@pytest_asyncio.fixture
async def emulator(domain: int) -> AsyncIterator[Go2Emulator]:
    async with Go2Emulator(domain) as emu:
        yield emu


async def test_kill_9_of_the_service_during_a_walk_stops_the_robot(
    emulator: Go2Emulator, domain: int, tmp_path: Path
) -> None:
    service = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "tests.go2.test_link_process",
        # the production heartbeat timeout (0.08 s): it is what this test is about
        json.dumps(settings_for(domain, tmp_path, connect_timeout=10.0).model_dump(mode="json")),
        cwd=ROOT,
        stdout=asyncio.subprocess.PIPE,
    )
    assert service.stdout is not None
    try:
        line = await asyncio.wait_for(service.stdout.readline(), START_TIMEOUT)
        service_link = json.loads(line)["link_pid"]
        await emulator.wait_for_request(is_move(0.4), 5.0)  # walking
        stopped = asyncio.ensure_future(
            emulator.wait_for_request(lambda r: r.api_id == SportApi.STOP_MOVE, 5.0)
        )
        zero = asyncio.ensure_future(emulator.wait_for_request(is_move(0.0), 5.0))
        killed_at = asyncio.get_running_loop().time()
        service.kill()
        stop, first_zero = await stopped, await zero
    finally:
        if service.returncode is None:
            service.kill()
        await service.wait()
    assert stop.at - killed_at < STOP + SCHEDULING, stop.at - killed_at
    assert first_zero.at >= stop.at  # StopMove first, then zero Move streamed
    assert os.kill(service_link, 0) is None  # the link outlives the service


async def test_kill_9_of_the_link_ends_the_skill_with_the_reason(
    emulator: Go2Emulator, domain: int, tmp_path: Path
) -> None:
    faults: list[RobotError] = []
    async with Go2Driver(settings_for(domain, tmp_path, **LOOSE)) as driver:
        driver.add_fault_listener(faults.append)
        skill = asyncio.create_task(driver.execute(walk(10.0)))
        await emulator.wait_for_request(is_move(0.4), 5.0)
        pid = driver.link.pid
        assert pid is not None
        t0 = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(
            LinkLostError, match=r"died \(killed by signal 9\).*may still be moving"
        ):
            await asyncio.wait_for(skill, 5.0)
        noticed = time.monotonic() - t0
    assert noticed < 0.5, noticed
    assert len(faults) == 1 and isinstance(faults[0], LinkLostError)


async def test_one_controller_and_watch_only_observers(
    emulator: Go2Emulator, domain: int, tmp_path: Path
) -> None:
    settings = settings_for(domain, tmp_path, **LOOSE)
    async with Go2Driver(settings) as driver:
        second = Go2Link(settings)
        with pytest.raises(LinkBusyError, match="held by another live service"):
            await second.open()
        observer = Go2Link(settings)
        await observer.open(observe=True)
        try:
            state = await observer.wait_state(2.0)
            assert state.soc is not None and state.mode >= 0
            with pytest.raises(NotConnectedError):
                await observer.call("StandUp")
            with pytest.raises(NotConnectedError):
                observer.clear_motion()
            assert driver.connected
        finally:
            await observer.close()


async def _serve(settings: Go2Settings) -> None:
    """The service side: connect, start a long Walk, say so, wait to be killed."""
    driver = Go2Driver(settings)
    await driver.connect()
    skill = asyncio.create_task(driver.execute(walk(20.0)))
    print(json.dumps({"link_pid": driver.link.pid}), flush=True)
    await skill


if __name__ == "__main__":
    asyncio.run(_serve(Go2Settings.model_validate_json(sys.argv[1])))
