"""Sweep trials through the real-robot path: one course emulator per worker, scored by its referee.

For `vlmpc eval --backend emulator` each worker process runs one `CourseEmulator` at a time —
the trial's course and seed, MuJoCo behind the Go1 UDP protocol and the RGB-D camera — and the
trial's episode drives it with the `emulator` backend: the Go1 driver over UDP on loopback, the
HTTP RGB-D camera, the planner, in real time. Success is the emulator's referee
(`/referee`, latched the moment the head is within the course's success radius), read by the
runner's referee mode; the planner never sees it.

The worker's ports are picked free by the first emulator and reused for the next trials (one
emulator at a time), so the worker's settings stay the same; a sweep over named robots
(`--robots`) serves each robot's emulator on the ports its robots file gives. The emulator is
closed when its trial ends, is cancelled (Ctrl-C in the sweep stops the episode first) or
fails.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import AsyncIterator

from server.eval.plan import Trial
from server.settings import Settings

log = logging.getLogger(__name__)

#: Frame age (and depth lag) a sweep worker accepts: its renderer runs on one thread
#: (LP_NUM_THREADS=1, see local.py) and shares the cores with other workers, so a head frame
#: can take most of a second. This is an evaluation stand-in, not a robot: the real Go1's
#: backends keep camera.max_frame_age_s.
SWEEP_FRAME_AGE_S = 1.5


def course_source(settings: Settings, name: str) -> str:
    """What an emulator loads for a sweep's course: a shipped name, or the file a configured
    folder or `--courses FILE` offers under that name."""
    from server.courses import CourseCatalog

    return str(CourseCatalog.from_settings(settings).resolve(name).source)


class EmulatorSlot:
    """The course emulator of one worker, and the settings that point the backend at it.
    Ports 0: picked free by the first emulator and kept; a named robot's are its own."""

    def __init__(self, settings: Settings, udp_port: int = 0, http_port: int = 0) -> None:
        self.settings = settings
        self.udp_port = udp_port
        self.http_port = http_port

    @contextlib.asynccontextmanager
    async def running(self, trial: Trial) -> AsyncIterator[Settings]:
        """Serve the trial's course; yields the settings for its episode."""
        from robot_driver.go1.course_emulator import CourseEmulator

        course = course_source(self.settings, trial.course)
        emulator = CourseEmulator(
            course, trial.seed, port=self.udp_port, camera_port=self.http_port
        )
        async with emulator:
            self.udp_port, self.http_port = emulator.address[1], emulator.http.port
            log.info("trial %s on emulator udp %d http %d", trial.key, *self.ports)
            yield self.for_emulator(emulator.camera_url)

    @property
    def ports(self) -> tuple[int, int]:
        return self.udp_port, self.http_port

    def for_emulator(self, camera_url: str) -> Settings:
        go1 = self.settings.go1.model_copy(
            update={
                "robot_host": "127.0.0.1",
                "robot_port": self.udp_port,
                "local_host": "127.0.0.1",
                "local_port": 0,
            }
        )
        camera = self.settings.camera.model_copy(
            update={
                "emulator_url": camera_url,
                "emulator_depth": True,
                "max_frame_age_s": max(self.settings.camera.max_frame_age_s, SWEEP_FRAME_AGE_S),
                "max_depth_lag_s": max(self.settings.camera.max_depth_lag_s, SWEEP_FRAME_AGE_S),
            }
        )
        runner = self.settings.runner.model_copy(update={"success": "referee"})
        return self.settings.model_copy(update={"go1": go1, "camera": camera, "runner": runner})
