"""A Go1 emulator in its own process for the benchmarks, answering probes on stdin/stdout.

Prints `port N` once listening (`--course FILE`: a course emulator, MuJoCo and its RGB-D
camera behind the UDP protocol, printing `port N URL` with its camera's stream URL). Reads
lines: `walk` -> waits for a moving command (walking, sidestepping or turning) and prints
`walk AT`; `still` -> registers a waiter for the next zero-velocity command, prints `armed`,
then `still AT` when it arrives. AT is the arrival time on CLOCK_MONOTONIC (time.monotonic()),
one clock for every process on the host, so the bench can subtract its own timestamps.

The robot has a computer of its own; on a shared bench machine its stand-in asks for real-time
priority (where the OS grants it, as the link process does) so that the figures measure the
service and the link, not the emulator's wait for a core behind unrelated work.
"""

from __future__ import annotations

import asyncio
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import contextlib

from robot_driver.go1.codec import HighCmd
from robot_driver.go1.emulator import Go1Emulator
from robot_driver.link.realtime import try_realtime

#: Above the service's loop (5), beside the link's (10): the robot is not this machine's work.
ROBOT_RT_PRIORITY = 10


def still(cmd: HighCmd) -> bool:
    return cmd.velocity == (0.0, 0.0) and cmd.yaw_speed == 0.0


def walking(cmd: HighCmd) -> bool:
    """Moving: walking, sidestepping or turning (any velocity)."""
    return not still(cmd)


async def main(course: str | None) -> None:
    try_realtime(ROBOT_RT_PRIORITY, "emulated robot", who="bench emulator")
    loop = asyncio.get_running_loop()
    async with contextlib.AsyncExitStack() as stack:
        if course is None:
            emulator = await stack.enter_async_context(Go1Emulator(port=0))
            print(f"port {emulator.address[1]}", flush=True)
        else:
            from robot_driver.go1.course_emulator import CourseEmulator

            served = await stack.enter_async_context(
                CourseEmulator(course, 0, port=0, camera_port=0)
            )
            emulator = served.emulator
            print(f"port {emulator.address[1]} {served.camera_url}", flush=True)
        while True:
            line = (await loop.run_in_executor(None, sys.stdin.readline)).strip()
            if not line:
                return
            if line == "walk":
                seen = await emulator.wait_for_command(walking, within=60.0)
                print(f"walk {seen.at!r}", flush=True)
            elif line == "still":
                waiter = asyncio.create_task(emulator.wait_for_command(still, within=10.0))
                await asyncio.sleep(0)  # the waiter is registered once the task has started
                print("armed", flush=True)
                seen = await waiter
                print(f"still {seen.at!r}", flush=True)


if __name__ == "__main__":
    asyncio.run(main(sys.argv[2] if sys.argv[1:2] == ["--course"] else None))
