"""JPEG frames on disk, addressed by the SHA-256 of their bytes.

A frame lives at `DATA_DIR/frames/ab/abcdef….jpg`; the same picture twice is stored once. The
encoding and the file write are CPU/disk work and run in a thread so the loop never waits on it.
"""

from __future__ import annotations

import asyncio
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

JPEG_QUALITY = 85


@dataclass(frozen=True, slots=True)
class StoredFrame:
    sha256: str
    path: str
    width: int
    height: int
    size: int


def encode_jpeg(rgb: npt.NDArray[np.uint8], quality: int = JPEG_QUALITY) -> bytes:
    """RGB HxWx3 uint8 -> JPEG bytes (OpenCV wants BGR)."""
    bgr = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR)
    ok, buffer = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return bytes(buffer)


class FrameStore:
    """Content-addressed JPEG files under one folder."""

    def __init__(self, data_dir: Path) -> None:
        self.data_dir = data_dir
        self.root = data_dir / "frames"

    def relative_path(self, sha256: str) -> str:
        return f"frames/{sha256[:2]}/{sha256}.jpg"

    def absolute(self, relative: str) -> Path:
        return self.data_dir / relative

    def _write(self, jpeg: bytes) -> str:
        sha = hashlib.sha256(jpeg).hexdigest()
        target = self.absolute(self.relative_path(sha))
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            partial = target.with_suffix(f".{os.getpid()}.part")
            partial.write_bytes(jpeg)
            os.replace(partial, target)
        return sha

    async def save(self, jpeg: bytes, width: int, height: int) -> StoredFrame:
        sha = await asyncio.to_thread(self._write, jpeg)
        return StoredFrame(sha, self.relative_path(sha), width, height, len(jpeg))

    async def read(self, relative: str) -> bytes:
        return await asyncio.to_thread(self.absolute(relative).read_bytes)
