"""The robot panel's sample and a trial that begins while a sample is being taken.

A sample reads each robot in turn; one robot's read may take a while (a probe connecting or
closing). A trial on another robot can begin in that time: the sample then holds that robot as
it was before the trial, and must not be served as current once the trial has begun (a clean-clone
CI run once listed a running trial's robot with no episode for a whole sample period).
"""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any, cast

from prometheus_client import CollectorRegistry

from robot_driver.robot import Robot
from server.backends.registry import BackendRegistry
from server.backends.spec import BackendEntry, BackendSpec
from server.health.monitor import HealthMonitor
from server.settings import Settings


class SlowToClose:
    """A probe's robot with no health view: the monitor closes it at once, and its close waits
    until the test lets it finish, so the sample taking it is still under way."""

    def __init__(self) -> None:
        self.closing = asyncio.Event()
        self.release = asyncio.Event()

    async def close(self) -> None:
        self.closing.set()
        await self.release.wait()


def unbuildable(spec: BackendSpec) -> Any:
    raise AssertionError("robot b is never probed in this test")


async def test_a_trial_begun_during_a_sample_is_seen_by_the_next_reader(tmp_path: Path) -> None:
    slow = SlowToClose()
    backends = BackendRegistry()
    backends.register(BackendEntry("a", lambda spec: cast(Robot, slow), True, "slow to close"))
    backends.register(BackendEntry("b", unbuildable, True, "the trial's robot"))
    trials: dict[str, tuple[str, Any]] = {}
    monitor = HealthMonitor(
        Settings(data_dir=tmp_path),
        backends,
        CollectorRegistry(),
        in_use=trials.get,
        default_method=lambda: "offline",
        sim_active=lambda: 0,
    )
    try:
        monitor.touch(frozenset({"a"}))  # starts sampling, with a probe of a
        await asyncio.wait_for(slow.closing.wait(), 10)  # the sample is inside a's probe
        async with monitor.hold("b"):
            trials["b"] = ("episode-1", object())
        slow.release.set()
        reports = {r["name"]: r for r in await monitor.current()}
        assert reports["b"]["episode_id"] == "episode-1", reports["b"]
    finally:
        slow.release.set()
        await monitor.close()
