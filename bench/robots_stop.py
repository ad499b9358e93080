"""Stop-all with two robots moving: the operator's `POST /api/stop-all` -> the first
zero-velocity packet at each of two emulated Go1s.

The service (this process: uvicorn, two runners) drives two named robots from a robots file,
each of kind `emulator`: its own link process, UDP and RGB-D camera over HTTP, against a course
emulator of its own in a process of its own (`emulator_probe.py --course`, MuJoCo behind the
Go1 protocol). Each round starts a trial on both robots (Left Large: turning in place), waits
until both move, and sends stop-all from an operator client in another process
(`stop_client.py`). All clocks are CLOCK_MONOTONIC. Prints p50/p99/max for each robot and for
the later of the two per round, then one JSON object on the last line. Never fails on timing.

    .venv/bin/python bench/robots_stop.py [--rounds 20] [--no-rt]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.service_load import EmulatorProcess, percentiles  # noqa: E402
from bench.stop_e2e import StopClient  # noqa: E402
from planner.base import Decision  # noqa: E402
from server.cli.serve import prioritise_loop  # noqa: E402
from server.settings import Settings  # noqa: E402
from tests.go1.conftest import loopback_settings  # noqa: E402
from tests.realpath.robots import write_emulator_robots  # noqa: E402
from tests.server.harness import TOKEN, Lab, live_server  # noqa: E402
from vlmpc_types import Magnitude, Skill  # noqa: E402

LAWN = ROOT / "tests" / "realpath" / "data" / "lawn.toml"
NAMES = ("emu-a", "emu-b")


async def one_round(server: Any, emulators: list[EmulatorProcess], client: StopClient) -> Any:
    """Each robot's seconds from stop-all to its first zero-velocity packet, or why not."""
    started = [await server.create(robot=name, method="scripted", budget_s=600) for name in NAMES]
    await asyncio.gather(*(emu.walking() for emu in emulators))
    for emu in emulators:
        await emu.arm_still()
    sent, _ = await client.ask("all", "sent", "done")
    arrived = [await emu.still_at() for emu in emulators]
    for episode in started:
        ended = await server.wait_ended(episode["id"], within=30)
        if ended["state"] != "stopped":
            return f"{ended['state']}: {ended['end_reason']}"
    return [at - float(sent) for at in arrived]


async def run(rounds: int, rt: bool) -> dict[str, Any]:
    emulators = [EmulatorProcess(str(LAWN)) for _ in NAMES]
    per_robot: dict[str, list[float]] = {name: [] for name in NAMES}
    later: list[float] = []
    failed: list[str] = []
    early: list[list[float]] = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            settings = Settings(
                data_dir=Path(tmp),
                token=TOKEN,
                robots_file=write_emulator_robots(
                    Path(tmp) / "robots.toml",
                    [(n, e.port, e.camera_url) for n, e in zip(NAMES, emulators, strict=True)],
                ),
                # the production watchdog times; each robot's address replaces the port
                go1=loopback_settings(1, heartbeat_timeout=0.1, state_timeout=0.3),
                runner={"live_fps": 0.0, "min_query_interval_s": 0.0, "success": "referee"},
                server={"loop_rt_priority": 5 if rt else 0},
            )
            loop_rt = prioritise_loop(settings)
            turn = Decision(Skill.LEFT, Magnitude.LARGE, reasoning="turn", raw=["no Left Large"])
            async with live_server(settings, Lab(script=[turn])) as server:
                client = StopClient(server.url)
                try:
                    for _ in range(rounds):
                        delays = await one_round(server, emulators, client)
                        if isinstance(delays, str):
                            failed.append(delays)
                            continue
                        if min(delays) < 0:  # a robot stood still before the stop was sent
                            early.append([round(d * 1e3, 2) for d in delays])
                            continue
                        for name, delay in zip(NAMES, delays, strict=True):
                            per_robot[name].append(delay)
                        later.append(max(delays))
                finally:
                    client.close()
    finally:
        for emu in emulators:
            emu.close()
    return {
        "rounds": rounds,
        "robots": list(NAMES),
        "per_robot": {name: percentiles(values) for name, values in per_robot.items()},
        "both_still": percentiles(later),
        "episodes_not_stopped": failed,
        #: rounds left out: a zero-velocity packet reached a robot before stop-all was sent
        "still_before_stop_ms": early,
        "loop_rt_priority": settings.server.loop_rt_priority if loop_rt else 0,
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--no-rt", action="store_true", help="the loop at normal scheduling")
    args = parser.parse_args()
    figures = asyncio.run(run(args.rounds, rt=not args.no_rt))
    for name, f in [*figures["per_robot"].items(), ("both still", figures["both_still"])]:
        print(
            f"stop-all -> {name:10} first zero-velocity packet: p50 {f['p50_ms']:.1f} ms  "
            f"p99 {f['p99_ms']:.1f} ms  max {f['max_ms']:.1f} ms  ({f['n']} rounds)"
        )
    for reason in figures["episodes_not_stopped"]:
        print(f"an episode ended otherwise: {reason}")
    for delays in figures["still_before_stop_ms"]:
        print(f"left out, a robot was still before the stop (ms from the stop): {delays}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
