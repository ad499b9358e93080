"""Fixtures: an emulator on 127.0.0.1 (free port) and a driver pointed at it."""

from __future__ import annotations

import asyncio
import os
import time
from collections.abc import AsyncIterator, Callable

import pytest

from robot_driver.go1.driver import Go1Driver
from robot_driver.go1.emulator import Go1Emulator
from robot_driver.go1.link_process import link_dir
from robot_driver.go1.settings import Go1Settings

#: The link's watchdog times in tests that are not about them (seconds).
LOADED_BOX_TIMEOUT = 2.0


def loopback_settings(port: int, **overrides: object) -> Go1Settings:
    """Driver settings for an emulator on loopback; never a 192.168.x address in tests."""
    values: dict[str, object] = {
        "robot_host": "127.0.0.1",
        "robot_port": port,
        "local_host": "127.0.0.1",
        "local_port": 0,
        # A loaded 2-core CI box can starve the event loop (bench/go1_loop measured heartbeat
        # gaps of 0.53 s at load 14; clean-clone CI runs saw the test process, which hosts the
        # emulator, stall 1.05 s): the tests of those trips set their own (tight) values; the
        # rest must not trip.
        "heartbeat_timeout": LOADED_BOX_TIMEOUT,
        "state_timeout": LOADED_BOX_TIMEOUT,
        "connect_timeout": 10.0,
        # One link process per test process and emulator; gone soon after the test.
        "link_socket": str(link_dir() / f"test-{os.getpid()}-{port}.sock"),
        "link_linger": 1.0,
        "link_exit_after": 5.0,
    }
    values.update(overrides)
    return Go1Settings.model_validate(values)


def loopback_camera(url: str, **overrides: object) -> dict[str, object]:
    """Camera settings for an emulator's stream on loopback. The emulator renders in the test
    process: on a loaded box its frames lag by up to ~2 s (a clean-clone run refused a 1.99 s
    old frame), so tests that are not about a frozen camera allow LOADED_BOX_TIMEOUT."""
    return {"emulator_url": url, "max_frame_age_s": LOADED_BOX_TIMEOUT, **overrides}


def loopback_health(**overrides: object) -> dict[str, object]:
    """Health settings for robots on loopback: the pre-flight's camera check allows frames as
    old as `loopback_camera` does (a clean-clone run refused a 0.63 s old one, limit 0.5 s)."""
    return {"camera_max_age_s": LOADED_BOX_TIMEOUT, **overrides}


@pytest.fixture
async def emulator() -> AsyncIterator[Go1Emulator]:
    async with Go1Emulator(port=0) as emu:
        yield emu


@pytest.fixture
async def driver(emulator: Go1Emulator) -> AsyncIterator[Go1Driver]:
    async with Go1Driver(loopback_settings(emulator.address[1])) as drv:
        yield drv


async def wait_until(predicate: Callable[[], bool], within: float, what: str) -> None:
    """Poll a condition another process makes true (no event crosses the process boundary)."""
    deadline = time.monotonic() + within
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"not within {within:g} s: {what}")
        await asyncio.sleep(0.005)
