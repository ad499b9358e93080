"""OpenCV `VideoCapture` camera: a device index, a video file, or an RTSP/HTTP (MJPEG) URL."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from robot_driver.cameras.base import ThreadedCamera
from robot_driver.errors import CameraError


class OpenCVCamera(ThreadedCamera):
    """Frames from `cv2.VideoCapture(source)`, converted to RGB. A failed read is camera loss."""

    def __init__(
        self, source: int | str, width: int | None = None, height: int | None = None
    ) -> None:
        super().__init__()
        self.source = source
        self.name = f"opencv:{source}"
        self._size = (width, height)
        self._capture: Any = None

    def _open(self) -> None:
        if isinstance(self.source, str) and "://" in self.source:
            capture = cv2.VideoCapture(self.source, cv2.CAP_FFMPEG)
        else:
            capture = cv2.VideoCapture(self.source)
        if not capture.isOpened():
            capture.release()
            raise CameraError(f"{self.name}: cannot open")
        width, height = self._size
        if width is not None:
            capture.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        if height is not None:
            capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        self._capture = capture

    def _read(self) -> tuple[npt.NDArray[np.uint8], None] | None:
        ok, bgr = self._capture.read()
        if not ok or bgr is None:
            raise CameraError("read failed (device gone or stream ended)")
        rgb: npt.NDArray[np.uint8] = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        return rgb, None

    def _release(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None
