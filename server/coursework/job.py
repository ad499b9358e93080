"""What a render worker does: one `RenderJob` (a validated course, a seed, a width) in, the
course's overhead map as PNG bytes out. Runs in the worker process (`server.coursework.worker`)."""

from __future__ import annotations

from dataclasses import dataclass

from robot_driver.sim.course import CourseFile


@dataclass(frozen=True, slots=True)
class RenderJob:
    """One overhead map: the course as validated, the placement seed and the image width."""

    spec: CourseFile
    seed: int | None
    width: int


def render_png(job: RenderJob) -> bytes:
    """The map as PNG (start arrow, goal ring, obstacle names). The world and its renderer
    (and GL context) are built for this picture and closed again before it returns."""
    import cv2

    from robot_driver.sim.course import place_seeded
    from robot_driver.sim.examples import CoursePictures

    course = place_seeded(job.spec, job.seed)
    size = (job.width, job.width * 3 // 4)
    with CoursePictures(course, job.seed or 0, view_size=size) as pictures:
        rgb = pictures.map()
    ok, png = cv2.imencode(".png", rgb[:, :, ::-1])
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return bytes(png)
