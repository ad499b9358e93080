"""`vlmpc serve` as a child process on a free loopback port, for tests that need a real one."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

from tests.server.harness import TOKEN, free_socket


class ServeProcess:
    def __init__(self, data_dir: Path, env: dict[str, str] | None = None) -> None:
        sock = free_socket()
        self.port = sock.getsockname()[1]
        sock.close()
        env = {**os.environ, "VLMPC_TOKEN": TOKEN, "VLMPC_RUNNER__LIVE_FPS": "0", **(env or {})}
        self.process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "server.cli.main",
                "serve",
                "--port",
                str(self.port),
                "--data-dir",
                str(data_dir),
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self.url = f"http://127.0.0.1:{self.port}"
        self.banner = self._wait_ready()

    def _wait_ready(self) -> list[str]:
        """Read the output until uvicorn says it listens (bounded by the test timeout)."""
        assert self.process.stdout is not None
        lines: list[str] = []
        for line in self.process.stdout:
            lines.append(line)
            if "Uvicorn running on" in line:
                # Keep reading, or the server blocks on a full pipe once its log grows.
                self.output = lines
                self._drainer = threading.Thread(target=self._drain, daemon=True)
                self._drainer.start()
                return list(lines)
        raise AssertionError("serve exited early:\n" + "".join(lines))

    def _drain(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.output.append(line)

    def kill(self) -> None:
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(10)

    def terminate(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)
        drainer = getattr(self, "_drainer", None)
        if drainer is not None:
            drainer.join(10)
        if self.process.stdout is not None:
            self.process.stdout.close()
