"""Service overhead per decision and frame latency to WebSocket viewers.

A real server (uvicorn on loopback, SQLite in a tmp folder, every step committed) runs episodes
on an instant fake robot with an instant scripted planner, so what is left of each step's wall
time is the service itself: observe, JPEG encode, frame file + DB commit, events. Then the same
episode with 1, 20 and 100 WebSocket viewers, which run in a separate process
(`ws_viewers.py`; `--viewer-processes N` spreads them), as browsers do: latency from a
frame's publication to its arrival (JPEG bytes received) at each viewer, the frames the bus
skipped and the viewers it dropped as too slow, and the service's resident memory before and
after. The frames are 320x240 noise, about 60 kB of JPEG each, one per step at about 25 steps/s.
Last, the largest count of viewers joins at once an episode 100 steps in: how long until the
last has its snapshot, and the longest the event loop stalled meanwhile.

    .venv/bin/python bench/service.py [--steps 200] [--viewers 1,20,100] [--no-rt]

The service's event loop runs at real-time priority where the OS grants it, as `vlmpc serve`
runs it (`server.loop_rt_priority`; `--no-rt`: normal scheduling, to compare).

Prints p50/p99 figures; the last line is one JSON object. Never fails on timing.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.service_load import ViewerProcess, rss_mb  # noqa: E402
from server.cli.serve import prioritise_loop  # noqa: E402
from server.events import StepRecordedEvent  # noqa: E402
from tests.server.harness import live_server, make_settings, next_event  # noqa: E402


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))] if ordered else 0.0


def step_cycles(steps: list[dict[str, Any]]) -> list[float]:
    """From one step's start to the next's, less the decision: all the service does per step,
    the step's own commit included (the overhead per decision stops where recording starts).
    The fake robot executes instantly, so no skill time is in it."""
    starts = [datetime.fromisoformat(s["started_at"]).timestamp() for s in steps]
    return [b - a - s["decide_seconds"] for a, b, s in zip(starts, starts[1:], steps, strict=False)]


async def join_storm(server: Any, viewers: int, steps: int) -> dict[str, float]:
    """`viewers` viewers join at once an episode that has recorded `steps` steps and runs on
    (a room opening the dashboard, or every viewer reconnecting): the time until the last has
    its snapshot, and the longest the service's event loop went without running a 1 ms ticker
    meanwhile (what the runner and the other viewers waited)."""
    server.lab.time_scale = 0.01
    bus = server.app_state().bus
    recorded = bus.subscribe(maxsize=100_000)
    episode = await server.create(budget_s=3.0 * (steps + 1000))
    for _ in range(steps):
        await next_event(recorded, StepRecordedEvent, within=60)
    recorded.close()
    gaps: list[float] = []
    done = asyncio.Event()

    async def ticker() -> None:
        last = time.perf_counter()
        while not done.is_set():
            await asyncio.sleep(0.001)  # pacing the probe, not synchronisation
            now = time.perf_counter()
            gaps.append(now - last)
            last = now

    probe = asyncio.create_task(ticker())
    watchers = ViewerProcess(f"{server.ws_url}/ws/episodes/{episode['id']}", viewers)
    await watchers.connected()
    done.set()
    await probe
    joined = (await watchers.result(stop=True)).get("snapshot_s", [0.0])
    await server.control(episode["id"], "stop")
    await server.wait_ended(episode["id"], within=60)
    return {
        f"join_{viewers}_viewers_snapshot_ms_max": round(max(joined) * 1000, 1),
        f"join_{viewers}_viewers_loop_stall_ms_max": round(max(gaps) * 1000, 1),
    }


async def run(
    steps: int, viewer_procs: int, counts: list[int], storm: bool = True, rt: bool = True
) -> dict[str, object]:
    results: dict[str, object] = {"steps": steps, "viewer_processes": viewer_procs}
    with tempfile.TemporaryDirectory() as tmp:
        settings = make_settings(Path(tmp), budget_s=3.0 * steps)
        if not rt:
            server_settings = settings.server.model_copy(update={"loop_rt_priority": 0})
            settings = settings.model_copy(update={"server": server_settings})
        granted = prioritise_loop(settings)
        results["loop_rt_priority"] = settings.server.loop_rt_priority if granted else 0
        async with live_server(settings) as server:
            server.lab.frame_size = (320, 240)
            created = await server.create()
            done = await server.wait_ended(created["id"], within=600)
            overhead = [s["wall_seconds"] - s["decide_seconds"] for s in done["steps"]]
            results["overhead_ms_p50"] = round(pct(overhead, 0.5) * 1000, 2)
            results["overhead_ms_p99"] = round(pct(overhead, 0.99) * 1000, 2)
            results["overhead_ms_mean"] = round(statistics.fmean(overhead) * 1000, 2)
            cycle = step_cycles(done["steps"])
            results["step_cycle_ms_p50"] = round(pct(cycle, 0.5) * 1000, 2)
            results["step_cycle_ms_p99"] = round(pct(cycle, 0.99) * 1000, 2)
            print(
                f"service overhead per decision: p50 {results['overhead_ms_p50']} ms, "
                f"p99 {results['overhead_ms_p99']} ms over {len(overhead)} steps; whole step "
                f"cycle (with its commit) p50 {results['step_cycle_ms_p50']} ms, "
                f"p99 {results['step_cycle_ms_p99']} ms"
            )
            bus = server.app_state().bus
            for viewers in counts:
                server.lab.time_scale = 0.01  # 30 ms per Walk Small: frames arrive paced
                rss_before = rss_mb()
                skipped, dropped = bus.dropped_frames, bus.overflowed
                episode = await server.create(budget_s=3.0 * min(steps, 100))
                # Held until the viewers (a process of their own, slow to start) are on.
                await server.control(episode["id"], "pause")
                url = f"{server.ws_url}/ws/episodes/{episode['id']}"
                procs = min(viewer_procs, viewers)
                share = [viewers // procs + (i < viewers % procs) for i in range(procs)]
                watchers = [ViewerProcess(url, n) for n in share]
                for w in watchers:
                    await w.connected()
                await server.control(episode["id"], "resume")
                ended = await server.wait_ended(episode["id"], within=600)
                latencies = [x for w in watchers for x in (await w.result())["latencies"]]
                results[f"rss_mb_{viewers}_viewers_before"] = rss_before
                results[f"rss_mb_{viewers}_viewers_after"] = rss_mb()
                key = f"frame_latency_ms_{viewers}_viewers"
                results[f"{key}_p50"] = round(pct(latencies, 0.5) * 1000, 2)
                results[f"{key}_p99"] = round(pct(latencies, 0.99) * 1000, 2)
                results[f"frames_received_{viewers}_viewers"] = len(latencies)
                results[f"frames_published_{viewers}_viewers"] = ended["step_count"]
                results[f"frames_skipped_{viewers}_viewers"] = bus.dropped_frames - skipped
                results[f"viewers_dropped_{viewers}_viewers"] = bus.overflowed - dropped
                print(
                    f"frame latency, {viewers} viewer(s): p50 {results[f'{key}_p50']} ms, "
                    f"p99 {results[f'{key}_p99']} ms ({len(latencies)} frames received of "
                    f"{viewers} x {ended['step_count']}; "
                    f"{results[f'frames_skipped_{viewers}_viewers']} skipped, "
                    f"{results[f'viewers_dropped_{viewers}_viewers']} viewers dropped)"
                )
            results["dropped_frames"] = bus.dropped_frames
            if storm:
                joins = await join_storm(server, max(counts), min(steps, 100))
                results.update(joins)
                print(
                    f"{max(counts)} viewers joining an episode of {min(steps, 100)} steps at "
                    f"once: the last has its snapshot after "
                    f"{joins[f'join_{max(counts)}_viewers_snapshot_ms_max']} ms; the event loop "
                    f"stalled at most {joins[f'join_{max(counts)}_viewers_loop_stall_ms_max']} ms"
                )
    if 1 in counts and 20 in counts:
        one = float(results["frame_latency_ms_1_viewers_p99"])  # type: ignore[arg-type]
        twenty = results["frame_latency_ms_20_viewers_p99"]
        results["aim_20_viewers_p99_ms"] = round(2 * one + 10, 2)
        print(
            f"20-viewer p99 {twenty} ms against the aim 2 x 1-viewer p99 + 10 ms = "
            f"{results['aim_20_viewers_p99_ms']} ms; RSS {results['rss_mb_1_viewers_before']} -> "
            f"{results[f'rss_mb_{counts[-1]}_viewers_after']} MiB"
        )
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument(
        "--viewer-processes", type=int, default=1, help="spread the viewers over N processes"
    )
    parser.add_argument(
        "--viewers", default="1,20,100", help="viewer counts to measure, comma-separated"
    )
    parser.add_argument(
        "--no-join-storm", action="store_true", help="skip the many-viewers-join-at-once probe"
    )
    parser.add_argument(
        "--no-rt", action="store_true", help="the service's loop at normal scheduling"
    )
    args = parser.parse_args()
    counts = [int(n) for n in args.viewers.split(",")]
    results = asyncio.run(
        run(args.steps, args.viewer_processes, counts, not args.no_join_storm, not args.no_rt)
    )
    print(json.dumps(results))


if __name__ == "__main__":
    main()
