"""Pictures made from a course without running an episode: labelled in-context examples for
VLM-PC+IC, the overhead map, and the head view at the start (for docs and course building).

Example file names are their labels as `vlm-pc+ic` reads them: an ordering number, then one or
two skills joined by `_` (`1_Crawl.jpg`, `4_Right_Backward.jpg`).
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from robot_driver.sim import robot_model as rm
from robot_driver.sim.course import Course
from robot_driver.sim.physics import SimWorld
from robot_driver.sim.render import RGB, SimRenderer
from vlmpc_types import Pose


def write_image(path: Path, rgb: RGB, quality: int = 90) -> Path:
    """Write an RGB image (PNG or JPEG by suffix), creating the folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    jpeg = path.suffix.lower() in (".jpg", ".jpeg")
    params = [cv2.IMWRITE_JPEG_QUALITY, quality] if jpeg else [cv2.IMWRITE_PNG_COMPRESSION, 9]
    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[:, :, ::-1]), params):
        raise OSError(f"could not write {path}")
    return path


class CoursePictures:
    """A course's world and renderer for still pictures; close() when done."""

    def __init__(
        self,
        course: Course,
        seed: int = 0,
        head_size: tuple[int, int] = (320, 240),
        view_size: tuple[int, int] = (480, 360),
    ) -> None:
        self.course = course
        self.world = SimWorld(course, np.random.default_rng(seed))
        self.renderer = SimRenderer(self.world, head_size, view_size)

    def head(self, pose: Pose | None = None, posture: str = "walk") -> RGB:
        self.world.reset(pose or self.course.start, rm.POSTURES[posture])
        return self.renderer.head(depth=False)[0]

    def chase(self, pose: Pose | None = None) -> RGB:
        self.world.reset(pose or self.course.start)
        return self.renderer.view("chase")

    def map(self) -> RGB:
        self.world.reset(self.course.start)
        return self.renderer.map_image()

    def examples(self, folder: Path) -> list[Path]:
        """Render every `[[examples]]` viewpoint as a labelled head image in `folder`."""
        written = []
        for i, example in enumerate(self.course.examples, start=1):
            pose = Pose(example.x, example.y, math.radians(example.yaw_deg))
            label = "_".join(skill.value for skill in example.best)
            rgb = self.head(pose, example.posture)
            written.append(write_image(folder / f"{i}_{label}.jpg", rgb))
        return written

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> CoursePictures:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
