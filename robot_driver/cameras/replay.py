"""Replay a folder of frames (or a recording made in that layout) as a live camera.

Layout: images (`*.png`, `*.jpg`) in name order; a depth map for an image is a `.npy` file
with the same stem (float32 metres, HxW). Frames are paced at `fps`; at the end the stream
either loops or ends with an end-of-stream error event, like a camera that went away.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from robot_driver.cameras.base import ThreadedCamera
from robot_driver.errors import CameraError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


class FolderCamera(ThreadedCamera):
    """Frames from image files in a folder, paced at `fps`."""

    def __init__(self, folder: str | Path, fps: float = 10.0, loop: bool = False) -> None:
        super().__init__()
        if fps <= 0:
            raise ValueError("fps must be positive")
        self.folder = Path(folder)
        self.name = f"replay:{self.folder.name}"
        self.fps, self.loop = fps, loop
        self._files: list[Path] = []
        self._index = 0
        self._next_at = 0.0
        self._pace = threading.Event()

    def _open(self) -> None:
        if not self.folder.is_dir():
            raise CameraError(f"{self.name}: {self.folder} is not a folder")
        self._files = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self._files:
            raise CameraError(f"{self.name}: no images in {self.folder}")
        self._next_at = time.monotonic()

    def _read(self) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32] | None] | None:
        if self._index >= len(self._files):
            if not self.loop:
                return None
            self._index = 0
        # Pacing, not synchronisation: a replay must not run faster than the camera did.
        delay = self._next_at - time.monotonic()
        if delay > 0:
            self._stopping.wait(delay)
        self._next_at = max(self._next_at + 1.0 / self.fps, time.monotonic())
        path = self._files[self._index]
        self._index += 1
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise CameraError(f"cannot read {path}")
        rgb = np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
        depth_path = path.with_suffix(".npy")
        depth = np.load(depth_path).astype(np.float32) if depth_path.exists() else None
        return rgb, depth

    def _release(self) -> None:
        self._files = []
