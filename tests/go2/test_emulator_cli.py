"""`vlmpc go2 emulate` as an operator runs it: a process that serves the sport service and the
state topics in the domain it was given, prints how to reach it, and stops on Ctrl-C."""

from __future__ import annotations

import asyncio
import signal
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from robot_driver.go2.idl import SPORT_SERVICE, RpcCode, SportApi
from tests.go2.dds_domains import free_domain
from tests.go2.rpc_client import ServiceClient

ROOT = Path(__file__).parents[2]


@pytest.fixture
def domain() -> Iterator[int]:
    with free_domain() as d:
        yield d


async def test_emulate_serves_its_domain_and_stops_on_ctrl_c(domain: int) -> None:
    process = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "server.cli.main",
        "go2",
        "emulate",
        "--domain",
        str(domain),
        "--quiet",
        cwd=ROOT,
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.DEVNULL,
    )
    assert process.stdout is not None
    try:
        banner = (await asyncio.wait_for(process.stdout.readline(), 30.0)).decode()
        assert f"DDS domain {domain} on lo" in banner and "200 Hz" in banner
        hint = (await asyncio.wait_for(process.stdout.readline(), 5.0)).decode()
        assert f'ChannelFactoryInitialize({domain}, "lo")' in hint
        async with ServiceClient(domain, SPORT_SERVICE) as sport:
            reply = await sport.call(SportApi.STAND_UP)
            assert reply.header.status.code == RpcCode.OK
            state = await sport.next_state(5.0)
            assert state.mode == 6  # joint lock: standing up
    finally:
        if process.returncode is None:
            process.send_signal(signal.SIGINT)
        code = await asyncio.wait_for(process.wait(), 10.0)
    assert code == 0


async def test_status_prints_the_link_health_mode_and_battery(domain: int) -> None:
    from robot_driver.go2.emulator import Go2Emulator
    from robot_driver.go2.settings import Go2Settings
    from robot_driver.link.process import socket_path_for
    from tests.go2.test_link_process import stop_link

    async with Go2Emulator(domain):
        process = await asyncio.create_subprocess_exec(
            sys.executable,
            "-m",
            "server.cli.main",
            "go2",
            "status",
            "--domain",
            str(domain),
            "--interface",
            "lo",
            "--seconds",
            "0.5",
            cwd=ROOT,
            stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.DEVNULL,
        )
        try:
            out, _ = await asyncio.wait_for(process.communicate(), 60.0)
        finally:
            # the link process `status` started lingers, streaming zero Moves: gone before the
            # domain is free for the next test
            await stop_link(socket_path_for(Go2Settings(domain=domain, interface="lo")))
    text = out.decode()
    assert process.returncode == 0, text
    assert f"Go2 in DDS domain {domain} on lo: answering" in text
    assert "link process       pid" in text and "battery            90 %" in text
    assert "mode / gait" in text and "colour only (no head depth)" in text
