"""The Go2 driver over real DDS on lo, against the kinematic emulator and Unitree's own SDK.

- Unitree's `ChannelSubscriber` (unitree_sdk2py, in its own process: this module run as a
  program) reads what the driver's link sends on rt/api/sport/request and gets the same
  messages as the SDK's own `SportClient` sends: Move (api 1008, the same JSON, no-reply),
  StopMove (1003, `{}`, a reply wanted), and Move re-sent at a steady 20 Hz while a skill runs.
- Clamps are applied and logged; stop and e-stop (Damp) go out at once; an e-stopped driver
  refuses motion; the operator's calls come back with the robot's code.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import logging
import statistics
import sys
import threading
import time
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import pytest
import pytest_asyncio

from robot_driver.errors import LimitExceededError
from robot_driver.go2.driver import EstopActiveError, Go2Driver
from robot_driver.go2.emulator import Go2Emulator
from robot_driver.go2.emulator_sport import SportMode
from robot_driver.go2.idl import SportApi
from tests.go2.dds_domains import free_domain
from tests.go2.test_link_process import LOOSE, is_move, settings_for, stop_link, walk

ROOT = Path(__file__).parents[2]
START_TIMEOUT, ANSWER_TIMEOUT = 30.0, 15.0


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


@pytest_asyncio.fixture
async def driver(emulator: Go2Emulator, domain: int, tmp_path: Path) -> AsyncIterator[Go2Driver]:
    async with Go2Driver(settings_for(domain, tmp_path, **LOOSE)) as d:
        yield d


class Listener:
    """The SDK process: a ChannelSubscriber on the request topic, and a SportClient."""

    def __init__(self, process: asyncio.subprocess.Process) -> None:
        self.process = process

    async def ask(self, op: str) -> Any:
        assert self.process.stdin is not None and self.process.stdout is not None
        self.process.stdin.write((json.dumps({"op": op}) + "\n").encode())
        await self.process.stdin.drain()
        line = await asyncio.wait_for(self.process.stdout.readline(), ANSWER_TIMEOUT)
        return json.loads(line)


@pytest_asyncio.fixture
async def listener(emulator: Go2Emulator, domain: int) -> AsyncIterator[Listener]:
    process = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "tests.go2.test_driver",
        str(domain),
        cwd=ROOT,
        stdin=asyncio.subprocess.PIPE,
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.DEVNULL,
    )
    assert process.stdout is not None
    try:
        await asyncio.wait_for(process.stdout.readline(), START_TIMEOUT)
        yield Listener(process)
    finally:
        process.kill()
        await process.wait()


def _message(record: dict[str, Any]) -> tuple[Any, ...]:
    """A request as the robot reads it, without its id (a time stamp) and arrival time."""
    return (
        record["api_id"],
        record["parameter"],
        record["noreply"],
        record["priority"],
        record["lease"],
        tuple(record["binary"]),
    )


async def test_the_sdk_reads_the_same_messages_from_the_driver_as_from_its_own_client(
    driver: Go2Driver, emulator: Go2Emulator, listener: Listener
) -> None:
    # Discovery first: the link streams zero Move while idle; once the SDK sees some, it
    # will see the whole skill.
    assert await listener.ask("matched")
    await driver.execute(walk(1.0))
    await emulator.wait_for_request(is_move(0.0), 2.0)  # after StopMove, zeros are streamed
    ours = await listener.ask("dump")
    theirs = await listener.ask("sdk")
    moves = [r for r in ours if r["api_id"] == SportApi.MOVE and json.loads(r["parameter"])["x"]]
    [stop] = [r for r in ours if r["api_id"] == SportApi.STOP_MOVE]
    [sdk_move, sdk_stop] = theirs
    assert {_message(m) for m in moves} == {_message(sdk_move)}
    assert _message(stop) == _message(sdk_stop)
    after = [r for r in ours if r["at"] > stop["at"]]
    assert after and all(r["parameter"] == '{"x": 0.0, "y": 0.0, "z": 0.0}' for r in after)
    # Re-sent at a steady 20 Hz for the skill's second (the first goes out at once).
    gaps = [b["at"] - a["at"] for a, b in itertools.pairwise(moves)]
    assert 18 <= len(moves) <= 23, len(moves)
    assert abs(statistics.median(gaps) - 0.05) < 0.01, gaps
    assert len({r["id"] for r in ours}) == len(ours)  # every request its own id


async def test_clamps_are_applied_and_logged(
    driver: Go2Driver, emulator: Go2Emulator, caplog: pytest.LogCaptureFixture
) -> None:
    fast = walk(0.3, vx=2.0)
    with caplog.at_level(logging.WARNING, logger="robot_driver.go2.driver"):
        result = await driver.execute(fast)
    assert result.applied.vx == 0.6 and result.clamped == ("vx",)
    assert [r for r in caplog.records if "vx 2->0.6" in r.message]
    with pytest.raises(LimitExceededError, match="cannot change it"):
        await driver.execute(fast.with_changes(body_height=-0.1))


async def test_stop_and_estop_win_at_once(driver: Go2Driver, emulator: Go2Emulator) -> None:
    skill = asyncio.create_task(driver.execute(walk(10.0)))
    await emulator.wait_for_request(is_move(0.4), 2.0)
    stopped = asyncio.ensure_future(
        emulator.wait_for_request(lambda r: r.api_id == SportApi.STOP_MOVE, 2.0)
    )
    asked = asyncio.get_running_loop().time()
    await driver.stop()
    result = await skill
    assert result.stopped and result.seconds < 2.0
    assert (await stopped).at - asked < 0.1
    damp = asyncio.ensure_future(emulator.wait_for_request(lambda r: r.api_id == SportApi.DAMP, 2))
    await driver.estop()
    await damp
    with pytest.raises(EstopActiveError):
        await driver.execute(walk(1.0))
    await driver.release_estop()
    await driver.recovery_stand()
    await driver.stand_up()  # each raises SportCallError unless the robot answered 0
    calls = [h.api_id for h in emulator.sport.handled if h.api_id != SportApi.MOVE]
    assert calls[-3:] == [SportApi.RECOVERY_STAND, SportApi.STAND_UP, SportApi.BALANCE_STAND]
    assert emulator.sport.mode is not SportMode.DAMPING


async def _sdk(domain: int) -> None:
    """The SDK side: record every request seen on rt/api/sport/request; answer commands."""
    from unitree_sdk2py.core.channel import ChannelFactoryInitialize, ChannelSubscriber
    from unitree_sdk2py.go2.sport.sport_client import SportClient
    from unitree_sdk2py.idl.unitree_api.msg.dds_ import Request_

    out = sys.stdout
    sys.stdout = sys.stderr  # the SDK prints; answers go to the real stdout only
    ChannelFactoryInitialize(domain, "lo")
    seen: list[dict[str, Any]] = []
    lock = threading.Condition()

    def record(request: Any) -> None:
        header = request.header
        with lock:
            seen.append(
                {
                    "at": time.monotonic(),
                    "id": header.identity.id,
                    "api_id": header.identity.api_id,
                    "parameter": request.parameter,
                    "noreply": header.policy.noreply,
                    "priority": header.policy.priority,
                    "lease": header.lease.id,
                    "binary": list(request.binary),
                }
            )
            lock.notify_all()

    subscriber = ChannelSubscriber("rt/api/sport/request", Request_)
    subscriber.Init(record, 64)
    client = SportClient()
    client.SetTimeout(2.0)
    client.Init()
    out.write("ready\n")
    out.flush()
    for line in sys.stdin:
        op = json.loads(line)["op"]
        if op == "matched":
            with lock:
                matched = lock.wait_for(lambda: len(seen) >= 3, ANSWER_TIMEOUT - 5)
                del seen[:]
            out.write(json.dumps(matched) + "\n")
            out.flush()
            continue
        if op == "sdk":
            with lock:
                del seen[:]
            client.Move(0.4, 0.0, 0.0)
            client.StopMove()
        with lock:
            answer = [
                r
                for r in seen
                if op == "dump" or r["api_id"] != SportApi.MOVE or json.loads(r["parameter"])["x"]
            ]
            del seen[:]
        out.write(json.dumps(answer) + "\n")
        out.flush()


if __name__ == "__main__":
    asyncio.run(_sdk(int(sys.argv[1])))
