"""Reaching a robot's link process: its socket, or a new process when none answers.

`LinkClient.open()` connects through this; a process started here (`link_spawn`: `python -m
module`, the robot's link process) is remembered so that, when it dies, the link can say how it
ended (exit code or signal).
"""

from __future__ import annotations

import asyncio
import logging
import subprocess
from collections.abc import Callable
from pathlib import Path

from robot_driver.errors import LinkLostError
from robot_driver.link.process import EXIT_BUSY, log_path, spawn_link
from robot_driver.link.settings import LinkSettings

log = logging.getLogger(__name__)

#: Polling for a starting link process's socket.
SPAWN_POLL = 0.02


class LinkStarter:
    """Connects to the link socket at `socket_path`, starting a link process when allowed."""

    def __init__(
        self,
        settings: LinkSettings,
        socket_path: Path,
        clock: Callable[[], float],
        *,
        module: str,
        label: str,
        hint: str,
    ) -> None:
        """`module`: the link process to start; `label` ("Go1") and `hint` ("vlmpc go1 link")
        name it in errors."""
        self._settings = settings
        self._module, self._label, self._hint = module, label, hint
        self._clock = clock
        self.socket_path = socket_path
        self.proc: subprocess.Popen[bytes] | None = None

    async def connect(self, protocol: Callable[[], asyncio.Protocol]) -> asyncio.Transport:
        """A connection to the link process; LinkLostError when none can be had in time."""
        loop = asyncio.get_running_loop()
        deadline = self._clock() + self._settings.link_start_timeout
        path = str(self.socket_path)
        while True:
            try:
                transport, _ = await loop.create_unix_connection(protocol, path)
            except (FileNotFoundError, ConnectionRefusedError) as exc:
                if not self._settings.link_spawn:
                    raise LinkLostError(
                        f"no {self._label} link process at {path} (start one: {self._hint})"
                    ) from exc
                self._spawn_or_check()
                if self._clock() > deadline:
                    raise LinkLostError(
                        f"the {self._label} link process did not start within "
                        f"{self._settings.link_start_timeout:g} s; see {log_path(self.socket_path)}"
                    ) from exc
                await asyncio.sleep(SPAWN_POLL)
                continue
            return transport

    def _spawn_or_check(self) -> None:
        if self.proc is None:
            self.proc = spawn_link(self._module, self._settings, self.socket_path)
            log.info(
                "%s: started link process %d for %s",
                self._label.lower(),
                self.proc.pid,
                self.socket_path,
            )
            return
        code = self.proc.poll()
        if code is None or code == EXIT_BUSY:
            return  # still starting, or another one is starting: keep knocking
        self.proc = None
        raise LinkLostError(
            f"the {self._label} link process exited with code {code} while starting; "
            f"see {log_path(self.socket_path)}"
        )

    def exit_note(self, pid: int | None) -> str:
        """How the process `pid` ended, when this side started it: ` (exit code 3)`, else ''."""
        proc = self.proc
        if proc is None or proc.pid != pid:
            return ""
        try:
            code = proc.wait(0.02)  # it has closed its socket: it is exiting or gone
        except subprocess.TimeoutExpired:
            return ""
        return f" (killed by signal {-code})" if code < 0 else f" (exit code {code})"
