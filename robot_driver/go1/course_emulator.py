"""`CourseEmulator`: the Go1 emulator inside a MuJoCo course, with the head camera as MJPEG.

One object for `vlmpc go1 emulate --course NAME` and for tests: the `CourseWorld` (a `SimRobot`
on the course, `SimMotion` moving it under the received HighCmd, a `SimCamera` on its head
served as MJPEG at `camera_url`, the referee) and the UDP `Go1Emulator` answering with
HighState from the sim. The real-robot path — `Go1Robot` = `Go1Driver` + `RgbdHttpCamera(base_url)`
(or colour only: `OpenCVCamera(camera_url)`) — then runs end to end without hardware, every
byte over loopback.

With `depth=True` (the default) the same HTTP port also serves the aligned 16-bit depth stream
and the intrinsics (depth_stream.py), as a D435 gives them; `/referee` says when the toy is
reached (referee.py), for evaluation harnesses only.
"""

from __future__ import annotations

from robot_driver.cameras.depth_stream import DepthRoutes
from robot_driver.cameras.sim import DEFAULT_FPS
from robot_driver.course_world import CourseWorld
from robot_driver.go1.crc import CrcVariant
from robot_driver.go1.emulated_health import EmulatedHealth
from robot_driver.go1.emulator import FaultInjection, Go1Emulator
from robot_driver.go1.settings import EMULATOR_CAMERA_PORT, EMULATOR_HEAD_SIZE, HIGH_LEVEL_PORT
from robot_driver.sim import SimRobot


class CourseEmulator(CourseWorld[Go1Emulator]):
    """Serves a course robot on (host, port) UDP and (host, camera_port) HTTP; port 0: any."""

    def __init__(
        self,
        course: str,
        seed: int = 0,
        *,
        randomize: bool = True,
        host: str = "127.0.0.1",
        port: int = HIGH_LEVEL_PORT,
        camera_port: int = EMULATOR_CAMERA_PORT,
        rate_hz: float = 500.0,
        fps: float = DEFAULT_FPS,
        head_size: tuple[int, int] = EMULATOR_HEAD_SIZE,
        crc_variant: CrcVariant = CrcVariant.SCRAMBLED,
        faults: FaultInjection | None = None,
        health: EmulatedHealth | None = None,
        depth: bool = True,
    ) -> None:
        sim = SimRobot(course, seed, randomize=randomize, head_size=head_size)
        super().__init__(sim, fps=fps, depth=depth, host=host, http_port=camera_port)
        self.depth = DepthRoutes(self.http, self.camera) if depth else None
        self.emulator = Go1Emulator(
            host=host,
            port=port,
            rate_hz=rate_hz,
            model=self.motion,
            crc_variant=crc_variant,
            faults=faults,
            health=health,
        )

    @property
    def address(self) -> tuple[str, int]:
        """The UDP address the driver talks to."""
        return self.emulator.address

    @property
    def camera_url(self) -> str:
        """The MJPEG stream for `OpenCVCamera`; `base_url` also has depth and intrinsics for
        `RgbdHttpCamera`."""
        return self.stream_url

    def describe(self) -> str:
        host, port = self.address
        return f"udp {host}:{port}, camera {self.camera_url}"
