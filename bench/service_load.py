"""The service load the Go1 benchmarks run under, and their helper processes.

`service_load()` makes the bench process a busy service: a real server (uvicorn on loopback,
SQLite, every step committed) running an episode that publishes a JPEG frame per step to N
WebSocket viewers (in a separate process, `ws_viewers.py`), plus an MJPEG stream of 640x480
frames at 30 fps (JPEG encoding in worker threads) read by two OpenCV readers. The Go1 side is
real: `EmulatorProcess` runs the emulator in its own process (`emulator_probe.py`), and the
driver's link process is started as in production.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from robot_driver.cameras.mjpeg import MjpegServer
from robot_driver.cameras.opencv import OpenCVCamera
from robot_driver.cameras.replay import FolderCamera

HERE = Path(__file__).resolve().parent
SEED = 3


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
    """p50/p99/max of |values| in milliseconds."""
    if not values:
        return {"p50_ms": 0.0, "p99_ms": 0.0, "max_ms": 0.0, "n": 0}
    arr = np.abs(np.asarray(values)) * 1e3
    return {
        "p50_ms": round(float(np.percentile(arr, 50)), 3),
        "p99_ms": round(float(np.percentile(arr, 99)), 3),
        "max_ms": round(float(arr.max()), 3),
        "n": len(values),
    }


def rss_mb(pid: int | None = None) -> float:
    """Resident set size of a process (default: this one) in MiB."""
    status = Path(f"/proc/{pid or os.getpid()}/status").read_text()
    for line in status.splitlines():
        if line.startswith("VmRSS:"):
            return round(int(line.split()[1]) / 1024, 1)
    return 0.0


class EmulatorProcess:
    """`emulator_probe.py` as a child process; probes answered with its arrival times."""

    def __init__(self, course: str | None = None) -> None:
        self.proc = subprocess.Popen(
            [
                sys.executable,
                str(HERE / "emulator_probe.py"),
                *(["--course", course] if course else []),
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        port, _, camera = self._read("port").partition(" ")
        self.port = int(port)
        #: the course emulator's camera stream (with `course`)
        self.camera_url = camera

    def _read(self, word: str) -> str:
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline().split()
        if not line or line[0] != word:
            raise RuntimeError(f"emulator probe said {line!r}, expected {word}")
        return " ".join(line[1:])

    def _ask(self, word: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(word + "\n")
        self.proc.stdin.flush()

    async def walking(self) -> float:
        """When the emulator received a walking command (from now on)."""
        self._ask("walk")
        return float(await asyncio.to_thread(self._read, "walk"))

    async def arm_still(self) -> None:
        """Register a waiter for the next zero-velocity command; returns once it is armed."""
        self._ask("still")
        await asyncio.to_thread(self._read, "armed")

    async def still_at(self) -> float:
        return float(await asyncio.to_thread(self._read, "still"))

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)
        if self.proc.stdout is not None:
            self.proc.stdout.close()


class ViewerProcess:
    """`ws_viewers.py`: N WebSocket viewers of one episode in their own process."""

    def __init__(self, url: str, viewers: int) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE / "ws_viewers.py"), url, str(viewers)],
            stdout=subprocess.PIPE,
            text=True,
        )

    async def connected(self) -> None:
        """Returns once every viewer has its socket open."""
        assert self.proc.stdout is not None
        line = await asyncio.to_thread(self.proc.stdout.readline)
        if not line.startswith("connected"):
            raise RuntimeError(f"viewers said {line!r}")

    async def result(self, stop: bool = False) -> dict[str, Any]:
        """Their latencies; `stop` ends them first (else: when the episode ends)."""
        if stop:
            self.proc.terminate()
        out, _ = await asyncio.to_thread(self.proc.communicate, timeout=120)
        lines = [line for line in out.splitlines() if line.startswith("{")]
        data: dict[str, Any] = json.loads(lines[-1]) if lines else {"latencies": []}
        return data


@dataclass
class Load:
    mjpeg_frames: list[int] = field(default_factory=lambda: [0])
    viewer_result: dict[str, Any] = field(default_factory=dict)


async def _read_mjpeg(url: str, stop: asyncio.Event, counts: list[int]) -> None:
    async with OpenCVCamera(url) as camera:
        while not stop.is_set():
            await camera.next_frame(within=5.0)
            counts[0] += 1


@contextlib.asynccontextmanager
async def service_load(server: Any, viewers: int) -> AsyncIterator[Load]:
    """MJPEG serving + a frame-publishing episode watched by `viewers` WebSocket viewers.

    `server` is a `tests.server.harness.LiveServer` whose lab has the fake backend.
    """
    load = Load()
    with tempfile.TemporaryDirectory() as tmp:
        write_frames(Path(tmp))
        async with FolderCamera(tmp, fps=30.0, loop=True) as source:
            mjpeg = MjpegServer(source, port=0)
            await mjpeg.start()
            stop_readers = asyncio.Event()
            readers = [
                asyncio.create_task(_read_mjpeg(mjpeg.url, stop_readers, load.mjpeg_frames))
                for _ in range(2)
            ]
            server.lab.time_scale = 0.01  # 30 ms per Walk Small: about 25 frames/s
            server.lab.frame_size = (320, 240)
            episode = await server.create(backend="fake", budget_s=3600.0)
            watchers = ViewerProcess(f"{server.ws_url}/ws/episodes/{episode['id']}", viewers)
            await watchers.connected()
            try:
                yield load
            finally:
                await server.control(episode["id"], "stop")
                load.viewer_result = await watchers.result()
                stop_readers.set()
                await asyncio.gather(*readers, return_exceptions=True)
                await mjpeg.close()
