"""Go1 command stream timing under load, and stop latency.

While the driver streams a walk command at 500 Hz, the same event loop serves an MJPEG stream
(JPEG encoding of 640x480 frames at 30 fps in worker threads, HTTP to two OpenCV readers) and
decodes the emulator's 500 Hz HighState. The emulator runs in its own thread and event loop,
standing in for the robot. Prints the command period error (how late each packet left against
its 2 ms schedule: p50, p99, max) and the stop latency (stop() call -> the stop packet received
by the emulator), then one JSON object on the last line. Never fails on timing.

    .venv/bin/python bench/go1_loop.py [--seconds 10] [--rate 500] [--stops 20]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from robot_driver.cameras.mjpeg import MjpegServer
from robot_driver.cameras.opencv import OpenCVCamera
from robot_driver.cameras.replay import FolderCamera
from robot_driver.go1.codec import Mode
from robot_driver.go1.driver import Go1Driver
from robot_driver.go1.emulator import Go1Emulator
from robot_driver.go1.settings import Go1Settings
from vlmpc_types import Gait, Magnitude, Skill, SkillCommand

SEED = 3


def start_emulator() -> tuple[Go1Emulator, asyncio.AbstractEventLoop, threading.Thread, Any]:
    ready = threading.Event()
    parts: dict[str, Any] = {}

    def serve() -> None:
        async def main() -> None:
            async with Go1Emulator(port=0) as emu:
                parts.update(emu=emu, loop=asyncio.get_running_loop(), done=asyncio.Event())
                ready.set()
                await parts["done"].wait()

        asyncio.run(main())

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    ready.wait(10.0)
    return parts["emu"], parts["loop"], thread, parts["done"]


def write_frames(folder: Path, count: int = 8) -> None:
    """Camera-like frames (gradients, boxes, a little noise), not worst-case random noise."""
    rng = np.random.default_rng(SEED)
    ys, xs = np.mgrid[0:480, 0:640]
    for i in range(count):
        img = np.stack([(xs // 3 + 20 * i) % 256, ys // 2, (xs + ys) // 5 % 256], axis=-1)
        img[120 + 10 * i : 300, 200:420] = rng.integers(0, 255, 3)
        noise = rng.integers(-6, 7, img.shape)
        cv2.imwrite(str(folder / f"{i:03d}.png"), np.clip(img + noise, 0, 255).astype(np.uint8))


def percentiles(values: list[float]) -> dict[str, float]:
    arr = np.abs(np.asarray(values)) * 1e3
    return {
        "p50_ms": float(np.percentile(arr, 50)),
        "p99_ms": float(np.percentile(arr, 99)),
        "max_ms": float(arr.max()),
    }


async def readers(url: str, stop: asyncio.Event, counts: list[int]) -> None:
    async with OpenCVCamera(url) as camera:
        while not stop.is_set():
            await camera.next_frame(within=5.0)
            counts[0] += 1


async def run(seconds: float, rate: float, stops: int) -> dict[str, Any]:
    emu, emu_loop, thread, done = start_emulator()
    settings = Go1Settings(
        robot_host="127.0.0.1",
        robot_port=emu.address[1],
        local_host="127.0.0.1",
        local_port=0,
        rate_hz=rate,
    )
    walk = SkillCommand(Skill.WALK, Magnitude.SMALL, 0.4, 0.0, 0.0, Gait.TROT, 0.0, seconds)
    with tempfile.TemporaryDirectory() as tmp:
        write_frames(Path(tmp))
        async with FolderCamera(tmp, fps=30.0, loop=True) as source, Go1Driver(settings) as drv:
            server = MjpegServer(source, port=0)
            await server.start()
            stop_readers = asyncio.Event()
            frames = [0]
            reader_tasks = [
                asyncio.create_task(readers(server.url, stop_readers, frames)) for _ in range(2)
            ]
            drv.link.period_errors.clear()
            t0 = time.monotonic()
            await drv.execute(walk)
            elapsed = time.monotonic() - t0
            errors = list(drv.link.period_errors)
            health = drv.health()

            latencies = []
            for _ in range(stops):
                await drv.drive(walk)
                drv.feed()
                future = asyncio.run_coroutine_threadsafe(
                    emu.wait_for_command(lambda c: c.mode == Mode.WALK and c.velocity[0] > 0, 2.0),
                    emu_loop,
                )
                await asyncio.wrap_future(future)
                still = asyncio.run_coroutine_threadsafe(
                    emu.wait_for_command(lambda c: c.velocity == (0.0, 0.0), 2.0), emu_loop
                )
                await asyncio.sleep(0.02)  # let the waiter register in the emulator's loop
                before = time.monotonic()
                await drv.stop()
                seen = await asyncio.wrap_future(still)
                latencies.append(seen.at - before)
            stop_readers.set()
            await asyncio.gather(*reader_tasks, return_exceptions=True)
            await server.close()
    emu_loop.call_soon_threadsafe(done.set)
    thread.join(5.0)
    return {
        "rate_hz": rate,
        "seconds": elapsed,
        "packets": len(errors),
        "period_error": percentiles(errors),
        "stop_latency": percentiles(latencies),
        "mjpeg_frames_read": frames[0],
        "send_rate_hz": health.send_rate_hz,
        "receive_rate_hz": health.receive_rate_hz,
        # Other work on the machine shows up in the tail figures; this says how much there was.
        "load_average_1min": os.getloadavg()[0],
        "cpus": os.cpu_count(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=500.0)
    parser.add_argument("--stops", type=int, default=20)
    args = parser.parse_args()
    figures = asyncio.run(run(args.seconds, args.rate, args.stops))
    pe, sl = figures["period_error"], figures["stop_latency"]
    print(
        f"command stream at {figures['rate_hz']:g} Hz for {figures['seconds']:.1f} s "
        f"({figures['packets']} packets, {figures['mjpeg_frames_read']} MJPEG frames served)"
    )
    print(
        f"period error  p50 {pe['p50_ms']:.3f} ms  p99 {pe['p99_ms']:.3f} ms  "
        f"max {pe['max_ms']:.3f} ms  (aim: p99 <= 1 ms)"
    )
    print(
        f"stop latency  p50 {sl['p50_ms']:.3f} ms  p99 {sl['p99_ms']:.3f} ms  "
        f"max {sl['max_ms']:.3f} ms  (bound: 50 ms)"
    )
    print(f"machine load average {figures['load_average_1min']:.2f} on {figures['cpus']} CPUs")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
