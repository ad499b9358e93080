"""Frames on disk, addressed by the SHA-256 of their bytes: JPEG colour and 16-bit PNG depth.

A frame lives at `DATA_DIR/frames/ab/abcdef….jpg` (depth: `….png`); the same picture twice is
stored once. The encoding and the file write are CPU/disk work and run in a thread so the loop
never waits on it.

Depth is kept as whole millimetres in a 16-bit PNG, the format a RealSense D435 itself
delivers (z16): lossless at that resolution, about a third of the float32 size. 0 means "no
reading" both ways (a RealSense's invalid pixels; NaN and infinity are stored as 0); readings
beyond 65.535 m are clipped.
"""

from __future__ import annotations

import asyncio
import hashlib
import os
import threading
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

JPEG_QUALITY = 85
DEPTH_UNITS_PER_M = 1000  # millimetres, as a D435's z16 stream
DEPTH_MAX_UNITS = np.iinfo(np.uint16).max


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


def depth_z16(depth_m: npt.NDArray[np.float32]) -> npt.NDArray[np.uint16]:
    """HxW float32 metres -> HxW uint16 millimetres (0: no reading), as a D435's z16."""
    units = np.nan_to_num(depth_m, nan=0.0, posinf=0.0, neginf=0.0) * DEPTH_UNITS_PER_M
    z16: npt.NDArray[np.uint16] = np.clip(np.rint(units), 0, DEPTH_MAX_UNITS).astype(np.uint16)
    return z16


def encode_depth_png(depth_m: npt.NDArray[np.float32]) -> bytes:
    """HxW float32 metres -> 16-bit PNG of millimetres (0: no reading)."""
    ok, buffer = cv2.imencode(".png", depth_z16(depth_m), [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not ok:
        raise ValueError("PNG encoding failed")
    return bytes(buffer)


def decode_depth_png(png: bytes) -> npt.NDArray[np.float32]:
    """16-bit PNG of millimetres -> HxW float32 metres."""
    z16 = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)
    if z16 is None or z16.dtype != np.uint16 or z16.ndim != 2:
        raise ValueError("not a 16-bit single-channel PNG depth image")
    depth: npt.NDArray[np.float32] = (z16 / np.float32(DEPTH_UNITS_PER_M)).astype(np.float32)
    return depth


class FrameStore:
    """Content-addressed image files (JPEG colour, PNG depth) under one folder."""

    def __init__(self, data_dir: Path) -> None:
        self.data_dir = data_dir
        self.root = data_dir / "frames"

    def relative_path(self, sha256: str, suffix: str = ".jpg") -> str:
        return f"frames/{sha256[:2]}/{sha256}{suffix}"

    def absolute(self, relative: str) -> Path:
        return self.data_dir / relative

    def _write(self, data: bytes, suffix: str) -> str:
        sha = hashlib.sha256(data).hexdigest()
        target = self.absolute(self.relative_path(sha, suffix))
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            # One partial file per writer: two threads may store the same picture at once.
            partial = target.with_suffix(f".{os.getpid()}-{threading.get_ident()}.part")
            partial.write_bytes(data)
            os.replace(partial, target)
        return sha

    async def save(self, data: bytes, width: int, height: int, suffix: str = ".jpg") -> StoredFrame:
        """Store encoded image bytes (`.jpg` colour or `.png` depth) once."""
        sha = await asyncio.to_thread(self._write, data, suffix)
        return StoredFrame(sha, self.relative_path(sha, suffix), width, height, len(data))

    async def save_jpeg(self, rgb: npt.NDArray[np.uint8]) -> tuple[bytes, StoredFrame]:
        """Encode RGB as JPEG and store it, in one trip to a thread (a step's decision frame)."""

        def encode_and_write() -> tuple[bytes, str]:
            jpeg = encode_jpeg(rgb)
            return jpeg, self._write(jpeg, ".jpg")

        jpeg, sha = await asyncio.to_thread(encode_and_write)
        height, width = rgb.shape[:2]
        return jpeg, StoredFrame(sha, self.relative_path(sha), int(width), int(height), len(jpeg))

    async def read(self, relative: str) -> bytes:
        return await asyncio.to_thread(self.absolute(relative).read_bytes)
