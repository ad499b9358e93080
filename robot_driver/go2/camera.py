"""The Go2's front camera: videohub GetImageSample (api 1001) over DDS, one JPEG per reply.

The service asks for the next image as soon as the last reply is in, at most `max_fps` times
a second, so frames come at the rate videohub serves them (the robot's 1280x720, the
emulator's 320x240 at 10 fps). A frame's time is when its request was sent: GetImageSample
carries no capture time, so the base class's freshness checks (`latest(max_age)`) judge the
age of the newest answer — a videohub that stops answering makes frames stale, one that kept
answering with an old picture would not be noticed (identical bytes cannot tell: a still scene
from the emulator's renderer is byte-identical too). JPEGs are decoded in a worker thread.
Colour only: the Go2 has no depth camera at the head.

The stream fails (the error event: a skill in flight stops) after `lost_after` seconds without
a good reply — no videohub reader, error codes, timeouts or undecodable JPEGs.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time

import cv2
import numpy as np
import numpy.typing as npt

from robot_driver.cameras.base import Camera
from robot_driver.errors import CameraError
from robot_driver.go2.dds import DdsNode
from robot_driver.go2.idl import VIDEO_SERVICE, VideoApi
from robot_driver.go2.rpc import RpcClient, describe_code

log = logging.getLogger(__name__)

#: The SDK client's timeout for one GetImageSample.
REQUEST_TIMEOUT = 1.0
#: How long start() waits for videohub's reader to match; the backends pass the link's
#: `connect_timeout`, so a robot that is off is refused after one wait, not the longer of two.
FIND_TIMEOUT = 2.0


def decode_jpeg(data: bytes) -> npt.NDArray[np.uint8] | None:
    """RGB of a JPEG, None when it does not decode (as the SDK's example, cv2.imdecode)."""
    bgr = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        return None
    return np.ascontiguousarray(bgr[:, :, ::-1])


class VideohubCamera(Camera):
    """The Go2's head camera through videohub, in DDS `domain` on `interface`."""

    name = "go2-videohub"

    def __init__(
        self,
        domain: int,
        interface: str,
        *,
        max_fps: float = 15.0,
        lost_after: float = 2.0,
        find_timeout: float = FIND_TIMEOUT,
    ) -> None:
        super().__init__()
        if max_fps <= 0 or lost_after <= 0:
            raise ValueError("max_fps and lost_after must be positive")
        self.domain, self.interface = domain, interface
        self.max_fps, self.lost_after, self.find_timeout = max_fps, lost_after, find_timeout
        self.requests = 0
        self.failures = 0
        self._node: DdsNode | None = None
        self._task: asyncio.Task[None] | None = None

    async def start(self) -> None:
        """Join the domain and find videohub; CameraError when it is not there."""
        if self._node is not None:
            return
        loop = asyncio.get_running_loop()
        node = self._node = DdsNode(self.domain, self.interface)
        rpc = RpcClient(node, VIDEO_SERVICE, loop)
        if not await rpc.wait_matched(self.find_timeout):
            await self.close()
            raise CameraError(
                f"{self.name}: no videohub in DDS domain {self.domain} on {self.interface} "
                f"in {self.find_timeout:g} s"
            )
        self._task = loop.create_task(self._pump(rpc), name="go2-videohub")

    async def close(self) -> None:
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        node, self._node = self._node, None
        if node is not None:
            node.close()

    async def _pump(self, rpc: RpcClient) -> None:
        period = 1.0 / self.max_fps
        good_at = time.monotonic()
        while True:
            asked = time.monotonic()
            self.requests += 1
            reply = await rpc.call(VideoApi.GET_IMAGE_SAMPLE, "{}", REQUEST_TIMEOUT)
            code = int(reply.header.status.code)
            problem = None
            if code != 0:
                problem = describe_code(code)
            else:
                problem = await self._take(bytes(reply.binary), asked)
            now = time.monotonic()
            if problem is None:
                good_at = now
            else:
                self.failures += 1
                if now - good_at > self.lost_after:
                    self._fail(CameraError(f"{self.name}: lost: {problem}"))
                    return
            await asyncio.sleep(max(0.0, asked + period - time.monotonic()))

    async def _take(self, jpeg: bytes, asked: float) -> str | None:
        """Publish a JPEG's frame, timed when it was asked for; the problem with it, or None."""
        if not jpeg:
            return "empty image"
        wall = time.time() - (time.monotonic() - asked)
        rgb = await asyncio.to_thread(decode_jpeg, jpeg)
        if rgb is None:
            return "undecodable JPEG"
        self._publish(rgb, captured_at=asked, wall_time=wall)
        return None
