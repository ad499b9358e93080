"""Robot backends (sim, go1, emulator, go2, go2-emulator) by name, built from config.

`registry` holds the names; each backend's module (`sim`, `go1`, `emulator`, `go2`,
`go2_emulator`) holds its entry
beside its builder; `cameras` is the Go1 head-camera table. The real backends' packages are
imported only when used, so the service starts without MuJoCo or a network.
"""

from __future__ import annotations

from server.backends.registry import BackendRegistry, default_backends
from server.backends.spec import BackendEntry, BackendSpec, FrameCallback, RobotFactory

__all__ = [
    "BackendEntry",
    "BackendRegistry",
    "BackendSpec",
    "FrameCallback",
    "RobotFactory",
    "default_backends",
]
