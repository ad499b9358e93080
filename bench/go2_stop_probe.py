"""A Go2 emulator (kinematic) in its own process for bench/stop_e2e.py --robot go2.

Prints `domain N` once serving (a DDS domain of its own on lo). Reads lines: `walk` -> waits
for a Move with vx > 0 and prints `walk AT`; `still` -> registers a waiter for the next
StopMove or zero Move, prints `armed`, then `still AT` when it arrives. AT is the arrival time
on CLOCK_MONOTONIC (the emulator's loop time), one clock for every process on the host.
"""

from __future__ import annotations

import asyncio
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from robot_driver.go2.emulator import Go2Emulator, ReceivedRequest
from robot_driver.go2.idl import SportApi
from tests.go2.dds_domains import free_domain


def walking(r: ReceivedRequest) -> bool:
    return r.api_id == SportApi.MOVE and json.loads(r.parameter)["x"] > 0.0


def still(r: ReceivedRequest) -> bool:
    if r.api_id == SportApi.STOP_MOVE:
        return True
    return r.api_id == SportApi.MOVE and not any(json.loads(r.parameter).values())


async def main() -> None:
    loop = asyncio.get_running_loop()
    with free_domain() as domain:
        async with Go2Emulator(domain) as emulator:
            print(f"domain {domain}", flush=True)
            while True:
                line = (await loop.run_in_executor(None, sys.stdin.readline)).strip()
                if not line:
                    return
                if line == "walk":
                    seen = await emulator.wait_for_request(walking, within=60.0)
                    print(f"walk {seen.at!r}", flush=True)
                elif line == "still":
                    waiter = asyncio.create_task(emulator.wait_for_request(still, within=10.0))
                    await asyncio.sleep(0)  # the waiter is registered once the task has started
                    print("armed", flush=True)
                    seen = await waiter
                    print(f"still {seen.at!r}", flush=True)


if __name__ == "__main__":
    asyncio.run(main())
