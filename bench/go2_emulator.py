"""What the Go2 emulator sustains on this machine: state rates, gaps, CPU, and RPC round trips.

Starts `vlmpc go2 emulate` (kinematic body) in its own process at each pair of rates, reads
rt/sportmodestate and rt/lowstate over DDS on lo for a while, and calls the sport service
(BalanceStand, the reply awaited) many times; then videohub GetImageSample back to back
against a course emulator. Prints per setting: the rates received, the
gaps between samples by their stamps (p50/p99/max), the emulator's CPU share of one core, and
the round trip's p50/p99; the last line is one JSON object. Never fails on timing.

    python bench/go2_emulator.py [--seconds 5] [--domain 60] [--calls 200]
"""

from __future__ import annotations

import argparse
import asyncio
import hashlib
import itertools
import json
import os
import signal
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robot_driver.go2.idl import SPORT_SERVICE, VIDEO_SERVICE, SportApi, VideoApi  # noqa: E402
from tests.go2.rpc_client import ServiceClient  # noqa: E402

SETTINGS = [(200.0, 100.0), (500.0, 500.0)]
#: A reply later than this counts as unanswered (the SDK's client gives up after 1 s).
CALL_TIMEOUT = 5.0


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def _gaps_ms(times: list[float]) -> dict[str, float]:
    gaps = [(b - a) * 1000 for a, b in itertools.pairwise(times)]
    if not gaps:
        return {"p50": 0.0, "p99": 0.0, "max": 0.0}
    return {"p50": _pct(gaps, 0.5), "p99": _pct(gaps, 0.99), "max": max(gaps)}


async def measure(domain: int, state_hz: float, low_hz: float, seconds: float, calls: int) -> dict:
    process = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "server.cli.main", "go2", "emulate", "--quiet",
        "--domain", str(domain), "--state-rate", str(state_hz), "--low-rate", str(low_hz),
        cwd=ROOT, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.DEVNULL,
    )  # fmt: skip
    assert process.stdout is not None
    try:
        await asyncio.wait_for(process.stdout.readline(), 30.0)
        async with ServiceClient(domain, SPORT_SERVICE) as sport:
            loop = asyncio.get_running_loop()
            await sport.next_state()
            sport.states.clear()
            sport.lows.clear()
            cpu0, t0 = _cpu_seconds(process.pid), loop.time()
            while loop.time() - t0 < seconds:
                await sport.next_state()
            elapsed = loop.time() - t0
            n_state, n_low = len(sport.states), len(sport.lows)
            # the emulator's own stamps: how evenly it publishes
            state_at = [s.stamp.sec + s.stamp.nanosec * 1e-9 for s in sport.states]
            cpu = (_cpu_seconds(process.pid) - cpu0) / elapsed
            trips, lost = [], 0
            for _ in range(calls):
                start = time.perf_counter()
                try:
                    await sport.call(SportApi.BALANCE_STAND, within=CALL_TIMEOUT)
                except TimeoutError:
                    lost += 1
                    continue
                trips.append((time.perf_counter() - start) * 1000)
        return {
            "state_hz_set": state_hz,
            "low_hz_set": low_hz,
            "state_hz": round(n_state / elapsed, 1),
            "low_hz": round(n_low / elapsed, 1),
            "state_gap_ms": {k: round(v, 2) for k, v in _gaps_ms(state_at).items()},
            "emulator_cpu_core_pct": round(100 * cpu, 1),
            "rpc_ms": {
                "p50": round(statistics.median(trips), 2) if trips else None,
                "p99": round(_pct(trips, 0.99), 2) if trips else None,
            },
            "rpc_unanswered": lost,
        }
    finally:
        if process.returncode is None:
            process.send_signal(signal.SIGINT)  # leaves DDS in order (Ctrl-C)
        await process.wait()


async def _turn(sport: ServiceClient) -> None:
    while True:
        sport.send(SportApi.MOVE, json.dumps({"x": 0.0, "y": 0.0, "z": 0.6}), noreply=True)
        await asyncio.sleep(0.2)  # a client's Move rate


async def videohub(domain: int, seconds: float) -> dict:
    """GetImageSample back to back against a course emulator (indoor-1, 320x240 at 10 fps)
    while the robot turns: calls served per second, and distinct frames among them."""
    process = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "server.cli.main", "go2", "emulate", "--quiet", "--course",
        "indoor-1", "--http-port", "0", "--domain", str(domain),
        cwd=ROOT, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.DEVNULL,
    )  # fmt: skip
    assert process.stdout is not None
    try:
        await asyncio.wait_for(process.stdout.readline(), 60.0)
        async with (
            ServiceClient(domain, VIDEO_SERVICE) as video,
            ServiceClient(domain, SPORT_SERVICE) as sport,
        ):
            # Turning on the spot, so each new render differs (a still scene renders the same).
            turning = asyncio.create_task(_turn(sport))
            trips, sizes, distinct = [], [], set()
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < seconds:
                start = time.perf_counter()
                reply = await video.call(VideoApi.GET_IMAGE_SAMPLE, within=CALL_TIMEOUT)
                trips.append((time.perf_counter() - start) * 1000)
                jpeg = bytes(reply.binary)
                sizes.append(len(jpeg))
                distinct.add(hashlib.sha1(jpeg).digest())
            elapsed = time.perf_counter() - t0
            turning.cancel()
        return {
            "calls_per_s": round(len(trips) / elapsed, 1),
            "fresh_frames_per_s": round(len(distinct) / elapsed, 1),
            "round_trip_ms": {
                "p50": round(statistics.median(trips), 2),
                "p99": round(_pct(trips, 0.99), 2),
            },
            "jpeg_bytes_p50": int(statistics.median(sizes)),
        }
    finally:
        if process.returncode is None:
            process.send_signal(signal.SIGINT)  # leaves DDS in order (Ctrl-C)
        await process.wait()


async def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--domain", type=int, default=60)
    parser.add_argument("--calls", type=int, default=200)
    args = parser.parse_args()
    results = []
    # A domain per run: a participant that just left may linger in the other side's discovery.
    for i, (state_hz, low_hz) in enumerate(SETTINGS):
        result = await measure(args.domain + i, state_hz, low_hz, args.seconds, args.calls)
        results.append(result)
        print(
            f"set {state_hz:g}/{low_hz:g} Hz: got {result['state_hz']}/{result['low_hz']} Hz, "
            f"state gaps p50 {result['state_gap_ms']['p50']} p99 {result['state_gap_ms']['p99']} "
            f"max {result['state_gap_ms']['max']} ms, emulator CPU "
            f"{result['emulator_cpu_core_pct']} % of a core, RPC round trip p50 "
            f"{result['rpc_ms']['p50']} p99 {result['rpc_ms']['p99']} ms, "
            f"{result['rpc_unanswered']} unanswered within {CALL_TIMEOUT:g} s"
        )
    video = await videohub(args.domain + len(SETTINGS), args.seconds)
    print(
        f"videohub GetImageSample back to back: {video['calls_per_s']} calls/s, "
        f"{video['fresh_frames_per_s']} fresh frames/s, round trip p50 "
        f"{video['round_trip_ms']['p50']} p99 {video['round_trip_ms']['p99']} ms, "
        f"JPEG {video['jpeg_bytes_p50']} bytes"
    )
    summary = {"bench": "go2_emulator", "load": os.getloadavg()[0], "runs": results}
    print(json.dumps(summary | {"videohub": video}))


if __name__ == "__main__":
    asyncio.run(main())
