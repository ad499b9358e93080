"""Sweep trials on the Go2 path: one Go2 course emulator per trial, scored by its referee.

For `vlmpc eval --backend go2-emulator` each worker process runs one `Go2CourseEmulator` at a
time — the trial's course and seed, MuJoCo behind the Go2's DDS interface and videohub — and
the trial's episode drives it with the `go2-emulator` backend: the Go2 driver, its link
process, DDS on loopback, the videohub camera, the planner, in real time. Success is the
emulator's referee (`/referee`), read by the runner's referee mode; the planner never sees it.

Each worker takes a DDS domain of its own for its life (an exclusive `flock` per id under the
link folder, ids `FIRST_DOMAIN`..`LAST_DOMAIN`), so two workers' emulators and links never
discover each other; its HTTP port is picked free by the first emulator and reused. A sweep
over named robots (`--robots`) uses each robot's own domain and referee port instead.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
from collections.abc import AsyncIterator

from robot_driver.link.process import link_dir
from server.eval.emulated import SWEEP_FRAME_AGE_S, course_source
from server.eval.plan import Trial
from server.settings import Settings

log = logging.getLogger(__name__)

#: Sweep workers' DDS domains: above the robot's 0, Unitree's 1 and the emulator's 42, below
#: the tests' 100-232.
FIRST_DOMAIN, LAST_DOMAIN = 60, 99


def claim_domain() -> tuple[int, int]:
    """(domain id, the fd whose lock holds it) for this process; RuntimeError when none is free."""
    folder = link_dir()
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    for domain in range(FIRST_DOMAIN, LAST_DOMAIN + 1):
        fd = os.open(folder / f"dds-domain-{domain}.lock", os.O_CREAT | os.O_RDWR, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        return domain, fd
    raise RuntimeError(f"every sweep DDS domain {FIRST_DOMAIN}..{LAST_DOMAIN} is taken")


class Go2EmulatorSlot:
    """The Go2 course emulator of one worker, and the settings that point the backend at it."""

    def __init__(self, settings: Settings, domain: int | None = None, http_port: int = 0) -> None:
        """`domain` None: claim a free sweep domain; a named robot's domain is its own."""
        self.settings = settings
        self._lock_fd: int | None = None
        if domain is None:
            domain, self._lock_fd = claim_domain()
        self.domain = domain
        self.http_port = http_port

    @contextlib.asynccontextmanager
    async def running(self, trial: Trial) -> AsyncIterator[Settings]:
        """Serve the trial's course; yields the settings for its episode."""
        from robot_driver.go2.emulator_course import Go2CourseEmulator

        course = course_source(self.settings, trial.course)
        emulator = Go2CourseEmulator(
            course, trial.seed, domain=self.domain, http_port=self.http_port
        )
        async with emulator:
            self.http_port = emulator.http.port
            log.info(
                "trial %s on go2 emulator domain %d http %d", trial.key, self.domain, self.http_port
            )
            yield self.for_emulator(emulator.referee_url)

    def for_emulator(self, referee_url: str) -> Settings:
        emu = self.settings.go2_emulator.model_copy(
            update={"domain": self.domain, "referee_url": referee_url}
        )
        camera = self.settings.camera.model_copy(
            update={"max_frame_age_s": max(self.settings.camera.max_frame_age_s, SWEEP_FRAME_AGE_S)}
        )
        runner = self.settings.runner.model_copy(update={"success": "referee"})
        return self.settings.model_copy(
            update={"go2_emulator": emu, "camera": camera, "runner": runner}
        )

    def close(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)
