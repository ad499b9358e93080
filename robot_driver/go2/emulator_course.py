"""`Go2CourseEmulator`: the Go2 emulator inside a MuJoCo course, its head camera on videohub.

The course world is the Go1 course emulator's, part for part (`CourseWorld`): a `SimRobot` on
the course, `SimMotion` moving it under the sport service's command (obstacles stop it), a
`SimCamera` on its head and `CourseReferee`. Only the front differs: DDS in a domain on `lo`
(`Go2Emulator`) instead of UDP HighCmd/HighState, and the camera as videohub GetImageSample
JPEGs (colour only: a Go2 has no depth camera at its head). For watching and for evaluation
harnesses the same HTTP server as the Go1's serves the head stream (`/stream.mjpg`) and
`GET /referee`, which says when the toy is reached; that is privileged knowledge of the world,
never a planner's.
"""

from __future__ import annotations

from robot_driver.cameras.sim import DEFAULT_FPS
from robot_driver.course_world import CourseWorld
from robot_driver.go1.emulated_health import EmulatedHealth
from robot_driver.go1.settings import EMULATOR_HEAD_SIZE
from robot_driver.go2.emulator import (
    EMULATOR_DOMAIN,
    EMULATOR_HTTP_PORT,
    LOW_HZ,
    STATE_HZ,
    Go2Emulator,
)
from robot_driver.sim import SimRobot, robot_model


class Go2CourseEmulator(CourseWorld[Go2Emulator]):
    """A Go2 on `course` in DDS `domain` on `interface`, HTTP on (host, http_port); 0: any."""

    def __init__(
        self,
        course: str,
        seed: int = 0,
        *,
        randomize: bool = True,
        domain: int = EMULATOR_DOMAIN,
        interface: str = "lo",
        host: str = "127.0.0.1",
        http_port: int = EMULATOR_HTTP_PORT,
        state_hz: float = STATE_HZ,
        low_hz: float = LOW_HZ,
        fps: float = DEFAULT_FPS,
        head_size: tuple[int, int] = EMULATOR_HEAD_SIZE,
        health: EmulatedHealth | None = None,
    ) -> None:
        # A Go2-sized body whose walk steps onto curbs and planks, as the Go2's gait does.
        sim = SimRobot(course, seed, randomize=randomize, head_size=head_size, body=robot_model.GO2)
        # Colour only: a Go2 has no depth camera at its head; the stream is for a person
        # watching, the robot path uses videohub.
        super().__init__(sim, fps=fps, depth=False, host=host, http_port=http_port)
        self.emulator = Go2Emulator(
            domain,
            interface,
            state_hz=state_hz,
            low_hz=low_hz,
            model=self.motion,
            health=health,
            camera=self.camera,
        )

    def describe(self) -> str:
        domain, interface = self.emulator.domain, self.emulator.interface
        return f"DDS domain {domain} on {interface}, referee {self.referee_url}"
