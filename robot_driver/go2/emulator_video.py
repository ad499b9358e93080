"""The emulated Go2's front camera service, videohub: GetImageSample answers with one JPEG.

As on the robot (`unitree_sdk2py/go2/video/video_client.py`), a client writes a `Request_` with
api id 1001 on `rt/api/videohub/request` and gets a `Response_` whose `binary` is the JPEG of
the newest camera frame. The frame comes from any `Camera` (the course emulator's head
`SimCamera`); each frame is JPEG-encoded once, in a worker thread, however often it is asked
for. A camera that has no frame (or has failed) answers 3202 (server internal), as the SDK's
server does when a handler fails; an unknown api id answers 3203.
"""

from __future__ import annotations

import asyncio
import logging

from robot_driver.cameras.base import Camera
from robot_driver.cameras.mjpeg import encode_jpeg
from robot_driver.errors import CameraError
from robot_driver.go2.idl import (
    API_ID_INTERNAL_API_VERSION,
    VIDEO_API_VERSION,
    Request_,
    Response_,
    RpcCode,
    VideoApi,
    response,
)

log = logging.getLogger(__name__)

#: How long GetImageSample waits for a frame (the SDK client's own timeout is 1 s).
FRAME_WAIT_S = 0.5
#: JPEG quality of the samples (the robot's are about this size per pixel).
JPEG_QUALITY = 85


class VideoHub:
    """Answers videohub requests from `camera`'s newest frame."""

    def __init__(self, camera: Camera, quality: int = JPEG_QUALITY) -> None:
        self.camera, self.quality = camera, quality
        self._cache: tuple[int, bytes] | None = None
        self._lock = asyncio.Lock()
        self.served = 0
        self.failed = 0

    async def jpeg(self) -> bytes:
        """The newest frame as JPEG (encoded once per frame)."""
        frame = await self.camera.latest(first_frame_within=FRAME_WAIT_S)
        async with self._lock:
            if self._cache is None or self._cache[0] != frame.seq:
                data = await asyncio.to_thread(encode_jpeg, frame.rgb, self.quality)
                self._cache = (frame.seq, data)
            return self._cache[1]

    async def handle(self, request: Request_) -> Response_ | None:
        """The reply to one request (None when it asked for none)."""
        api_id = int(request.header.identity.api_id)
        code, data, binary = RpcCode.OK, "", b""
        if api_id == API_ID_INTERNAL_API_VERSION:
            data = VIDEO_API_VERSION
        elif api_id == VideoApi.GET_IMAGE_SAMPLE:
            try:
                binary = await self.jpeg()
                self.served += 1
            except (CameraError, TimeoutError) as exc:
                log.warning("go2 emulator: no camera frame for GetImageSample: %s", exc)
                self.failed += 1
                code = RpcCode.SERVER_INTERNAL
        else:
            code = RpcCode.SERVER_API_NOT_IMPL
        if request.header.policy.noreply:
            return None
        return response(request, code, data, binary)
