"""The Go2 path for the stop bench: a `go2emu` backend (the real Go2Robot, its link process and
DDS on lo, a test-pattern camera) against `go2_stop_probe.py`'s emulator, and that probe."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.service_load import EmulatorProcess
from robot_driver.go2.robot import Go2Robot
from robot_driver.go2.settings import Go2Settings
from server.backends import BackendRegistry
from server.backends.spec import BackendEntry
from server.settings import Settings
from tests.faults.rig import PatternCamera
from tests.server.harness import Lab

HERE = Path(__file__).resolve().parent


class Go2ProbeProcess(EmulatorProcess):
    """`go2_stop_probe.py` as a child process, with EmulatorProcess's walk/still probes."""

    def __init__(self) -> None:  # the probes are the same; only the child and its address differ
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE / "go2_stop_probe.py")],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        self.domain = int(self._read("domain"))


@dataclass
class Go2Lab(Lab):
    domain: int = 0
    link: dict[str, Any] = field(default_factory=dict)

    def backends(self, settings: Settings | None = None) -> BackendRegistry:
        registry = super().backends(settings)

        def build(spec: object) -> Go2Robot:
            go2 = Go2Settings(domain=self.domain, interface="lo", **self.link)
            return Go2Robot(go2, camera=PatternCamera(), name="go2emu")

        entry = BackendEntry("go2emu", build, True, "Go2 driver against the emulator")
        entry.skill_table = "go2"
        registry.register(entry)
        return registry
