"""The operator's side of `stop_e2e.py`, in its own process (as a browser or a script is).

    python bench/stop_client.py HTTP_URL TOKEN

Reads lines from stdin:
- `rest ID`   : POST /api/episodes/ID/stop; prints `sent T0` (taken just before sending),
                then `done STATUS` when the reply is in.
- `estop ID`  : the same with POST /api/episodes/ID/estop.
- `all`       : the same with POST /api/stop-all (every robot).
- `wsopen ID` : opens /ws/episodes/ID with the token, reads the snapshot; prints `open`.
- `wsstop`    : sends {"type": "stop"} on it; prints `sent T0`, then `done ack` on the ack.
T0 is CLOCK_MONOTONIC (time.monotonic()), comparable with the emulator's arrival times.

The operator's browser runs on a machine of its own; on a shared bench machine this stand-in
asks for real-time priority where the OS grants it (as the emulated robot does), so that the
time after T0 is the service's and the link's, not this process waiting for a core.
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from pathlib import Path

import httpx
from websockets.sync.client import ClientConnection, connect

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from robot_driver.link.realtime import try_realtime

#: The operator's machine is not this one's work (see the docstring).
CLIENT_RT_PRIORITY = 10


def main(url: str, token: str) -> None:
    try_realtime(CLIENT_RT_PRIORITY, "operator client", who="bench stop client")
    auth = {"Authorization": f"Bearer {token}"}
    ws: ClientConnection | None = None
    sockets = contextlib.ExitStack()
    with httpx.Client(base_url=url, timeout=30, headers=auth) as client:
        for line in sys.stdin:
            words = line.split()
            if not words:
                continue
            if words[0] in ("rest", "estop", "all"):
                path = {
                    "rest": f"/api/episodes/{words[-1]}/stop",
                    "estop": f"/api/episodes/{words[-1]}/estop",
                    "all": "/api/stop-all",
                }[words[0]]
                t0 = time.monotonic()
                response = client.post(path)
                print(f"sent {t0!r}", flush=True)
                print(f"done {response.status_code}", flush=True)
            elif words[0] == "wsopen":
                ws_url = url.replace("http", "ws", 1) + f"/ws/episodes/{words[1]}"
                sockets = contextlib.ExitStack()
                ws = sockets.enter_context(connect(ws_url, additional_headers=auth, max_size=None))
                while json.loads(ws.recv())["type"] != "snapshot":
                    pass
                print("open", flush=True)
            elif words[0] == "wsstop" and ws is not None:
                t0 = time.monotonic()
                ws.send(json.dumps({"type": "stop"}))
                print(f"sent {t0!r}", flush=True)
                for message in ws:
                    if isinstance(message, str) and json.loads(message).get("type") == "ack":
                        break
                print("done ack", flush=True)
                sockets.close()
                ws = None


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
