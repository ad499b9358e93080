"""Cameras behind one async seam: RealSense, OpenCV, folder replay, the sim; an MJPEG server."""

from robot_driver.cameras.base import DEFAULT_MAX_AGE, Camera, Frame, ThreadedCamera

__all__ = ["DEFAULT_MAX_AGE", "Camera", "Frame", "ThreadedCamera"]
