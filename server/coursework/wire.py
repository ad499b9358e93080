"""The render worker's wire format: length-prefixed pickles over the child's stdin and stdout.

Both ends are this package (the parent starts the child with its own interpreter), so pickle
carries the validated course as it is; nothing from a request is unpickled. A frame is a 4-byte
big-endian length and that many bytes; a frame over MAX_FRAME is refused (a broken stream).
"""

from __future__ import annotations

import asyncio
import pickle
import struct
from typing import IO, Any

HEADER = struct.Struct(">I")
MAX_FRAME = 64 * 1024 * 1024  # a 1280x960 PNG is a few MB


class WireError(Exception):
    """The other end sent something that is not a frame (or closed mid-frame)."""


def encode(message: Any) -> bytes:
    body = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    if len(body) > MAX_FRAME:
        raise WireError(f"frame of {len(body)} bytes is over {MAX_FRAME}")
    return HEADER.pack(len(body)) + body


def _size(header: bytes) -> int:
    (size,) = HEADER.unpack(header)
    if size > MAX_FRAME:
        raise WireError(f"frame of {size} bytes is over {MAX_FRAME}")
    return int(size)


def read_sync(stream: IO[bytes]) -> Any | None:
    """The next message, or None at a clean end of the stream (the child's side)."""
    header = stream.read(HEADER.size)
    if not header:
        return None
    if len(header) < HEADER.size:
        raise WireError("stream ended inside a frame header")
    size = _size(header)
    body = stream.read(size)
    if len(body) < size:
        raise WireError("stream ended inside a frame")
    return pickle.loads(body)


def write_sync(stream: IO[bytes], message: Any) -> None:
    stream.write(encode(message))
    stream.flush()


async def read_async(stream: asyncio.StreamReader) -> Any:
    """The next message (the parent's side); IncompleteReadError when the child is gone."""
    size = _size(await stream.readexactly(HEADER.size))
    return pickle.loads(await stream.readexactly(size))
