"""End-to-end stop latency: the operator's stop -> the first zero-velocity packet at the robot.

Every hop is a real part in its own place: an operator client process (`stop_client.py`)
sends `POST /api/episodes/{id}/stop` (REST), `{"type": "stop"}` on the episode's WebSocket
(the dashboard's STOP button) or `POST /api/episodes/{id}/estop` (the e-stop: damping, whose
packet has zero velocity too; the bench releases it before the next walk); the service (this
process: uvicorn, the runner, the Go1Robot with a test-pattern camera) tells the link
process; the link process sends the packet; the emulator, in a process of its own, notes its
arrival. All three clocks are CLOCK_MONOTONIC.
The service's event loop runs at real-time priority where the OS grants it, as `vlmpc serve`
runs it (`server.loop_rt_priority`; `--no-rt` for normal scheduling, to compare). Each stop
lands mid-Walk (Walk Large, 7 s) of its own episode, under the go1_loop load: a
second episode publishing frames to 10 WebSocket viewers (another process) and an MJPEG stream
to two OpenCV readers. Prints p50/p99/max per path, then one JSON object on the last line.
Never fails on timing.

`--robot go2`: REST and WebSocket stops through the Go2 path — Go2Robot, its link process, DDS
on lo, a kinematic Go2 emulator in its own process (`go2_stop_probe.py`); the first StopMove or
zero Move at the emulator ends the measurement (the JSON gains `"robot": "go2"`; the e-stop is
measured on the Go1 path only).

    .venv/bin/python bench/stop_e2e.py [--stops 50] [--viewers 10] [--no-rt] [--robot go1|go2]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from types import SimpleNamespace
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.service_load import EmulatorProcess, percentiles, service_load  # noqa: E402
from robot_driver.go1.driver import Go1Driver  # noqa: E402
from server.cli.serve import prioritise_loop  # noqa: E402
from tests.faults.rig import Go1Lab  # noqa: E402
from tests.go1.conftest import loopback_settings  # noqa: E402
from tests.server.fakes import walk  # noqa: E402
from tests.server.harness import TOKEN, live_server, make_settings  # noqa: E402
from vlmpc_types import Magnitude  # noqa: E402


class StopClient:
    def __init__(self, url: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).parent / "stop_client.py"), url, TOKEN],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )

    async def ask(self, line: str, *expect: str) -> list[str]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        answers = []
        for word in expect:
            answer = (await asyncio.to_thread(self.proc.stdout.readline)).split()
            if not answer or answer[0] != word:
                raise RuntimeError(f"stop client said {answer!r}, expected {word}")
            answers.append(answer[1] if len(answer) > 1 else "")
        return answers

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait(10)
        if self.proc.stdout is not None:
            self.proc.stdout.close()


async def one_stop(
    server: Any, emu: EmulatorProcess, client: StopClient, path: str, backend: str = "go1emu"
) -> float | str:
    """Seconds from the operator's stop to the emulator's first zero-velocity packet (< 0:
    a watchdog had stopped the robot first), or why the episode did not end stopped."""
    created = await server.create(backend=backend, method="scripted")
    episode = str(created["id"])
    await emu.walking()
    if path == "ws":
        await client.ask(f"wsopen {episode}", "open")
    await emu.arm_still()
    if path == "ws":
        sent, _ = await client.ask("wsstop", "sent", "done")
    else:
        sent, _ = await client.ask(f"{path} {episode}", "sent", "done")
    at = await emu.still_at()
    done = await server.wait_ended(episode, within=30)
    if done["state"] != "stopped":
        return f"{done['state']}: {done['end_reason']}"
    return at - float(sent)


async def release_estop(lab: Go1Lab, port: int) -> None:
    """Take the link over once (it lingers between episodes) to leave damping."""
    async with Go1Driver(loopback_settings(port, **lab.link)) as driver:
        await driver.release_estop()


PATHS = ("rest", "ws", "estop")


async def run(stops: int, viewers: int, rt: bool = True, robot: str = "go1") -> dict[str, Any]:
    lab: Any
    paths = PATHS
    if robot == "go2":
        from bench.go2_lab import Go2Lab, Go2ProbeProcess

        emu: EmulatorProcess = Go2ProbeProcess()
        lab = Go2Lab(script=[walk(Magnitude.LARGE)], domain=emu.domain)  # type: ignore[attr-defined]
        backend, paths = "go2emu", ("rest", "ws")
    else:
        emu = EmulatorProcess()
        lab = Go1Lab(script=[walk(Magnitude.LARGE)])
        lab.emulator = SimpleNamespace(address=("127.0.0.1", emu.port))
        backend = "go1emu"
    results: dict[str, list[float]] = {path: [] for path in PATHS}
    preempted = dict.fromkeys(PATHS, 0)
    failed: list[str] = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            # The production watchdog times (the test rig's are looser), one link for all.
            lab.link = {
                "heartbeat_timeout": 0.1 if robot == "go1" else 0.08,
                "state_timeout": 0.3,
                "link_socket": str(Path(tmp) / "link.sock"),
                "link_linger": 5.0,
            }
            settings = make_settings(Path(tmp) / "data", budget_s=3000.0)
            if not rt:
                server_settings = settings.server.model_copy(update={"loop_rt_priority": 0})
                settings = settings.model_copy(update={"server": server_settings})
            loop_rt = prioritise_loop(settings)
            async with live_server(settings, lab) as server, service_load(server, viewers):
                client = StopClient(server.url)
                try:
                    for i in range(len(paths) * stops):
                        path = paths[i % len(paths)]
                        latency = await one_stop(server, emu, client, path, backend)
                        if path == "estop":
                            await release_estop(lab, emu.port)
                        if isinstance(latency, str):
                            failed.append(latency)
                        elif latency < 0:
                            preempted[path] += 1
                        else:
                            results[path].append(latency)
                finally:
                    client.close()
    finally:
        emu.close()
    return {
        "robot": robot,
        "stops_per_path": stops,
        "rest": percentiles(results["rest"]),
        "websocket": percentiles(results["ws"]),
        "estop": percentiles(results["estop"]),
        "preempted_by_watchdog": preempted,
        "episodes_not_stopped": failed,
        "ws_viewers": viewers,
        "loop_rt_priority": settings.server.loop_rt_priority if loop_rt else 0,
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--stops", type=int, default=50, help="stops per path (REST, WebSocket, e-stop)"
    )
    parser.add_argument("--viewers", type=int, default=10)
    parser.add_argument(
        "--no-rt", action="store_true", help="the service's loop at normal scheduling"
    )
    parser.add_argument("--robot", choices=("go1", "go2"), default="go1")
    args = parser.parse_args()
    figures = asyncio.run(run(args.stops, args.viewers, rt=not args.no_rt, robot=args.robot))
    labels = (
        ("rest", "REST POST .../stop"),
        ("websocket", "WebSocket stop"),
        ("estop", "REST POST .../estop"),
    )
    for key, label in labels:
        f = figures[key]
        print(
            f"{label:20} -> first zero-velocity packet: p50 {f['p50_ms']:.1f} ms  "
            f"p99 {f['p99_ms']:.1f} ms  max {f['max_ms']:.1f} ms  ({f['n']} stops mid-Walk; "
            f"aim p99 <= 10 ms)"
        )
    print(
        f"stops a watchdog got to first (the loaded loop stalled): "
        f"{figures['preempted_by_watchdog']}; load average {figures['load_average_1min']:.2f} "
        f"on {figures['cpus']} CPUs; service loop SCHED_FIFO priority "
        f"{figures['loop_rt_priority'] or 'none (normal scheduling)'}"
    )
    for reason in figures["episodes_not_stopped"]:
        print(f"an episode ended otherwise: {reason}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
