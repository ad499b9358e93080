"""The Go2 link's Move stream under load: period error of the link's stream thread (how late
each Move left against its 20 Hz schedule) and the gaps between Moves as a kinematic Go2
emulator receives them (another process: `go2_stop_probe.py` is not needed, the emulator runs
here), while `--burners` processes keep the cores busy. Prints percentiles, then one JSON
object on the last line. Never fails on timing.

    .venv/bin/python bench/go2_move_stream.py [--seconds 20] [--burners 2]
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import json
import multiprocessing
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.service_load import percentiles
from robot_driver.go2.driver import Go2Driver
from robot_driver.go2.emulator import Go2Emulator, ReceivedRequest
from robot_driver.go2.idl import SportApi
from robot_driver.go2.settings import Go2Settings
from tests.go2.dds_domains import free_domain
from tests.go2.test_link_process import walk


def _burn(stop: Any) -> None:
    x = 0
    while not stop.is_set():
        x = (x * 31 + 7) % 1_000_003


async def run(seconds: float, burners: int) -> dict[str, Any]:
    stop = multiprocessing.Event()
    procs = [multiprocessing.Process(target=_burn, args=(stop,)) for _ in range(burners)]
    for p in procs:
        p.start()
    arrivals: list[float] = []
    try:
        with free_domain() as domain, tempfile.TemporaryDirectory() as tmp:
            settings = Go2Settings(
                domain=domain, interface="lo", link_socket=str(Path(tmp) / "go2.sock")
            )
            async with Go2Emulator(domain) as emulator, Go2Driver(settings) as driver:

                def moving(r: ReceivedRequest) -> bool:
                    if r.api_id == SportApi.MOVE and json.loads(r.parameter)["x"] > 0:
                        arrivals.append(r.at)
                    return False

                watch = asyncio.ensure_future(emulator.wait_for_request(moving, seconds + 5))
                await driver.link.period_errors(clear=True)
                await driver.execute(walk(seconds, vx=0.3))
                errors = await driver.link.period_errors()
                watch.cancel()
    finally:
        stop.set()
        for p in procs:
            p.join()
    gaps = [b - a for a, b in itertools.pairwise(arrivals)]
    return {
        "seconds": seconds,
        "burners": burners,
        "period_error": percentiles(errors),
        "arrival_gap": percentiles(gaps),
        "moves_received": len(arrivals),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--burners", type=int, default=2)
    args = parser.parse_args()
    f = asyncio.run(run(args.seconds, args.burners))
    for key, label in (("period_error", "stream period error"), ("arrival_gap", "Move gaps")):
        p = f[key]
        print(
            f"{label:20} p50 {p['p50_ms']:.1f} ms  p99 {p['p99_ms']:.1f} ms  "
            f"max {p['max_ms']:.1f} ms  (n {p['n']})"
        )
    print(f"load average {f['load_average_1min']:.2f} on {f['cpus']} CPUs")
    print(json.dumps(f))


if __name__ == "__main__":
    main()
