"""A step's JPEG made small enough for an MCP image block.

Claude refuses tool images over about 1 MB (the MCP SDK's screenshot example says so); the
decision frames are far smaller (320x240, ~30-60 kB), but a camera set to a large size is not,
so a frame over `MAX_IMAGE_BYTES` is re-encoded at a lower quality, then halved in size, until
it fits. The work runs in a thread: the service's event loop never decodes an image.
"""

from __future__ import annotations

import asyncio

import cv2
import numpy as np

#: Under Claude's ~1 MB limit with room for the base64 and the JSON around it.
MAX_IMAGE_BYTES = 900_000
QUALITIES = (85, 70, 50)


def fit_jpeg(data: bytes, limit: int = MAX_IMAGE_BYTES) -> bytes:
    """`data` itself when it fits, else a smaller JPEG of the same picture."""
    if len(data) <= limit:
        return data
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError("the stored frame is not a JPEG that can be decoded")
    while True:
        for quality in QUALITIES:
            ok, encoded = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
            if ok and encoded.size <= limit:
                return encoded.tobytes()
        height, width = image.shape[:2]
        if min(height, width) < 32:
            raise ValueError("the frame cannot be made small enough")
        image = cv2.resize(image, (width // 2, height // 2), interpolation=cv2.INTER_AREA)


async def fit_jpeg_async(data: bytes, limit: int = MAX_IMAGE_BYTES) -> bytes:
    if len(data) <= limit:
        return data
    return await asyncio.to_thread(fit_jpeg, data, limit)
