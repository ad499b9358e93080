"""Frame delay to the live Foxglove view against the WebSocket dashboard's, and what the view
costs the runner.

A real server (uvicorn on loopback, SQLite in a tmp folder, every step committed, the live
Foxglove view on) runs episodes on a fake robot (320x240 noise frames, about 60 kB of JPEG,
one per step at about 25 steps/s) with an instant scripted planner. Viewers run in their own
processes, as the Foxglove app and a browser do: a dashboard viewer (`ws_viewers.py`, the
`/ws/episodes/{id}` socket) and a Foxglove client (this file with `--viewer PORT`: the public
ws-protocol, `/head/image` subscribed). The delay is from a frame's publication (the event's
`ts`, which is also the Foxglove message's log time) to its arrival, wall clock. After a
warm-up, pairs of runs, alternated:
the dashboard alone (view on, nobody subscribed), both at once on the same frames, and the
service's overhead per step in each (wall time less the decision and the fake skill).

    .venv/bin/python bench/foxglove_delay.py [--steps 200] [--rounds 2]

Prints p50/p99 figures; the last line is one JSON object. Never fails on timing.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

HEADER = struct.Struct("<BIQ")  # messageData: opcode, subscription id, log time (ns)
TIME_SCALE = 0.01  # the fake robot holds a skill for 1 % of its duration


async def foxglove_viewer(port: int) -> None:
    """`--viewer PORT`: subscribe to /head/image, print `connected`, then one JSON line of
    delays when the server closes or SIGTERM comes."""
    import signal

    from websockets.asyncio.client import connect

    delays: list[float] = []
    stop = asyncio.Event()
    asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, stop.set)
    offered: Any = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
    async with connect(f"ws://127.0.0.1:{port}", subprotocols=offered, max_size=None) as ws:

        async def read() -> None:
            subscribed = False
            async for raw in ws:
                if isinstance(raw, str):
                    message = json.loads(raw)
                    if message.get("op") == "advertise" and not subscribed:
                        (image,) = [c for c in message["channels"] if c["topic"] == "/head/image"]
                        sub = {"id": 1, "channelId": image["id"]}
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [sub]}))
                        subscribed = True
                        print("connected 1", flush=True)
                    continue
                _, _, log_time = HEADER.unpack_from(raw)
                delays.append(time.time() - log_time / 1e9)

        reader = asyncio.create_task(read())
        await asyncio.wait(
            {reader, asyncio.create_task(stop.wait())}, return_when=asyncio.FIRST_COMPLETED
        )
        reader.cancel()
    print(json.dumps({"latencies": delays}), flush=True)


class FoxgloveViewerProcess:
    def __init__(self, port: int) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, __file__, "--viewer", str(port)], stdout=subprocess.PIPE, text=True
        )

    async def connected(self) -> None:
        assert self.proc.stdout is not None
        line = await asyncio.to_thread(self.proc.stdout.readline)
        if not line.startswith("connected"):
            raise RuntimeError(f"the Foxglove viewer said {line!r}")

    async def result(self) -> list[float]:
        self.proc.terminate()
        out, _ = await asyncio.to_thread(self.proc.communicate, timeout=120)
        lines = [line for line in out.splitlines() if line.startswith("{")]
        return list(json.loads(lines[-1])["latencies"]) if lines else []


async def episode(server: Any, steps: int, foxglove_port: int | None) -> dict[str, Any]:
    """One paced episode watched by a dashboard viewer, and by a Foxglove viewer if a port is
    given; their delays and the overhead per decision."""
    from bench.service import pct
    from bench.service_load import ViewerProcess

    server.lab.time_scale = TIME_SCALE  # 30 ms per Walk Small: frames arrive paced
    created = await server.create(budget_s=3.0 * steps)
    await server.control(created["id"], "pause")  # held until the viewers are on
    dashboard = ViewerProcess(f"{server.ws_url}/ws/episodes/{created['id']}", 1)
    await dashboard.connected()
    fox = FoxgloveViewerProcess(foxglove_port) if foxglove_port is not None else None
    if fox is not None:
        await fox.connected()
    await server.control(created["id"], "resume")
    ended = await server.wait_ended(created["id"], within=600)
    dash = (await dashboard.result())["latencies"]
    fox_delays = await fox.result() if fox is not None else []
    # the step's wall time less the decision and the fake robot's paced skill
    overhead = [
        s["wall_seconds"] - s["decide_seconds"] - s["skill_seconds"] * TIME_SCALE
        for s in ended["steps"]
    ]

    def ms(values: list[float], q: float) -> float:
        return round(pct(values, q) * 1000, 2)

    return {
        "frames": ended["step_count"],
        "dashboard_p50_ms": ms(dash, 0.5),
        "dashboard_p99_ms": ms(dash, 0.99),
        "dashboard_frames": len(dash),
        "foxglove_p50_ms": ms(fox_delays, 0.5),
        "foxglove_p99_ms": ms(fox_delays, 0.99),
        "foxglove_frames": len(fox_delays),
        "overhead_ms_p50": ms(overhead, 0.5),
        "overhead_ms_p99": ms(overhead, 0.99),
    }


async def run(steps: int, rounds: int) -> dict[str, Any]:
    from tests.server.harness import live_server, make_settings

    results: dict[str, Any] = {"steps": steps, "rounds": rounds}
    runs: dict[str, list[dict[str, Any]]] = {"dashboard_alone": [], "with_foxglove": []}
    with tempfile.TemporaryDirectory() as tmp:
        settings = make_settings(Path(tmp), budget_s=3.0 * steps)
        server_settings = settings.server.model_copy(update={"foxglove_port": 0})
        settings = settings.model_copy(update={"server": server_settings})
        async with live_server(settings) as server:
            server.lab.frame_size = (320, 240)
            port = server._app.state.foxglove.port
            await episode(server, 20, None)  # warm-up: imports, first JPEGs, the database
            for _ in range(rounds):  # alternated, so a change in the machine's load hits both
                runs["dashboard_alone"].append(await episode(server, steps, None))
                runs["with_foxglove"].append(await episode(server, steps, port))
    for name, measured in runs.items():
        for key in measured[0]:
            results[f"{name}_{key}"] = [m[key] for m in measured]
    for alone, both in zip(runs["dashboard_alone"], runs["with_foxglove"], strict=True):
        print(
            f"dashboard alone (view on, nobody subscribed): frame delay p50 "
            f"{alone['dashboard_p50_ms']} ms, p99 {alone['dashboard_p99_ms']} ms; service "
            f"overhead per step p50 {alone['overhead_ms_p50']} ms, "
            f"p99 {alone['overhead_ms_p99']} ms"
        )
        print(
            f"dashboard and Foxglove on the same {both['frames']} frames: dashboard p50 "
            f"{both['dashboard_p50_ms']} ms, p99 {both['dashboard_p99_ms']} ms "
            f"({both['dashboard_frames']} received); Foxglove p50 {both['foxglove_p50_ms']} ms, "
            f"p99 {both['foxglove_p99_ms']} ms ({both['foxglove_frames']} received); service "
            f"overhead per step p50 {both['overhead_ms_p50']} ms, "
            f"p99 {both['overhead_ms_p99']} ms"
        )
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=2, help="alternated pairs of runs")
    parser.add_argument("--viewer", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.viewer is not None:
        asyncio.run(foxglove_viewer(args.viewer))
        return
    print(json.dumps(asyncio.run(run(args.steps, args.rounds))))


if __name__ == "__main__":
    main()
