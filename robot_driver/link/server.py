"""A robot's link process: its protocol's end (`RobotEnd`), served to one controller over a
Unix socket. Every robot's link process is this server with its own end:

    service (LinkClient) ──frames over a Unix socket──► LinkServer ──RobotEnd──► robot
        Go1: UdpLink, HighCmd at 500 Hz (robot_driver/go1/link_server.py)
        Go2: DdsLink, Move at 20 Hz over DDS (robot_driver/go2/link_server.py)

One controller at a time: a HELLO while another controller's connection is open is REFUSED
(the holder may be slow; it is not dead until its connection closes). Observers (HELLO with
`role: observer`, e.g. a health check) are welcome any time: they get states, health and trips
and may send nothing else. A lock file next to the socket keeps a second link process off the
same robot (lock.py); a connection is session.py's, the commands it may send the end's.

The heartbeat. Every frame from the controller carries its send time; a frame older than
`heartbeat_timeout` is refused (counted as `stale_commands`), a fresh one is a heartbeat. When
the newest heartbeat is older than `heartbeat_timeout` (service killed, hung, event loop
stalled) the sender thread drops the motion by itself (zero velocity, streamed on); a closed
connection without RELEASE (kill -9) does the same at once. `stance_after` seconds later the
link lowers the robot (`RobotEnd.lower`: stand down; an e-stopped robot stays in damping) and
revokes the lost controller. A new controller that attaches to a lowered robot first gets it
stood up (`RobotEnd.stand_up`) and is welcomed after that. Without a controller the process exits
`exit_after` seconds after a loss, `linger` seconds after an orderly release (None: never).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from robot_driver.link.end import RobotEnd, WatchdogTrip
from robot_driver.link.frames import (
    PROTOCOL_VERSION,
    Frame,
    FrameError,
    Kind,
    json_frame,
    state_frame,
)
from robot_driver.link.lock import LinkLock
from robot_driver.link.realtime import try_realtime
from robot_driver.link.session import Session
from robot_driver.link.settings import LinkSettings

log = logging.getLogger(__name__)

#: States forwarded to the controller per second at most (it needs the pose, not 500 Hz).
STATE_FORWARD_HZ = 100.0
#: Health goes with every forwarded state, and at least this often (a silent robot).
HEALTH_HZ = 10.0
#: How often the link checks heartbeat, stance and exit times.
WATCH_PERIOD = 0.005
#: A frame stamped this far in the future is refused too (a peer on another clock).
FUTURE_TOLERANCE = 0.05
#: States are skipped while this much is queued for a controller that does not read.
MAX_QUEUED = 256 * 1024
#: A refused peer that does not close its end is closed after this long.
REFUSED_GRACE = 2.0
#: Stale commands are logged the first time and then every this many times.
STALE_LOG_EVERY = 100


class LinkServer:
    """The link process's body; `run()` returns when the process should exit."""

    def __init__(
        self,
        end: RobotEnd,
        settings: LinkSettings,
        socket_path: Path,
        *,
        exit_after: float | None,
        linger: float | None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.settings = settings
        self.socket_path = socket_path
        self.exit_after = exit_after or None
        self.linger = linger
        self._clock = clock
        self.end = end
        #: what the log lines say this link is ("go1 link")
        self.label = f"{settings.link_name().split('-', 1)[0]} link"
        self.controller: Session | None = None
        #: Read-only peers (health checks): they get STATE, HEALTH and TRIP, and send nothing.
        self.observers: set[Session] = set()
        self.lost_at: float | None = None
        self.lowered = False
        self._free_since = clock()
        self._free_after: float | None = linger
        self._last_forward = -1.0
        self._health_sent_at = -1.0
        self._stopping = asyncio.Event()
        self._lock = LinkLock(socket_path)
        self._tasks: set[asyncio.Task[None]] = set()

    # lifecycle ---------------------------------------------------------------------------
    async def run(self) -> None:
        self._lock.take()
        # The loop thread carries the stop path (frame in, packet out): real-time too.
        try_realtime(self.settings.link_rt_priority, "link event loop")
        server: asyncio.AbstractServer | None = None
        try:
            with contextlib.suppress(FileNotFoundError):
                self.socket_path.unlink()  # a dead link's socket: the lock says it is ours now
            await self.end.open(on_trip=self._on_trip, on_state=self._on_state)
            loop = asyncio.get_running_loop()
            server = await loop.create_unix_server(lambda: Session(self), str(self.socket_path))
            self.socket_path.chmod(0o600)
            for sig in (signal.SIGTERM, signal.SIGINT):
                loop.add_signal_handler(sig, self._stopping.set)
            log.info("%s process %d serving %s", self.label, os.getpid(), self.socket_path)
            await self._watch()
        finally:
            if server is not None:
                server.close()
            for session in (self.controller, *self.observers):
                if session is not None:
                    session.close()
            with contextlib.suppress(FileNotFoundError):
                self.socket_path.unlink()
            await self.end.close()
            self._lock.release()
            log.info("%s process %d exits", self.label, os.getpid())

    async def _watch(self) -> None:
        while not self._stopping.is_set():
            now = self._clock()
            self._check(now)
            if now - self._health_sent_at >= 1.0 / HEALTH_HZ:
                self._send_health()
            await asyncio.sleep(WATCH_PERIOD)

    def _check(self, now: float) -> None:
        timeout = self.settings.heartbeat_timeout
        if (
            self.controller is not None
            and self.lost_at is None
            and now - self.end.heartbeat_at > timeout
        ):
            self._lose(f"heartbeat of pid {self.controller.pid} lost", now)
        lost_at = self.lost_at
        if lost_at is not None and not self.lowered and now - lost_at >= self.settings.stance_after:
            self._lower()
        free_after = self._free_after
        if (
            self.controller is None
            and free_after is not None
            and now - self._free_since >= free_after
        ):
            log.info("%s: no controller for %.1f s; exiting", self.label, now - self._free_since)
            self._stopping.set()

    # controller events ---------------------------------------------------------------------
    def on_frame(self, session: Session, f: Frame) -> None:
        if f.kind is Kind.HELLO:
            self._hello(session, f)
            return
        if session.refused:
            return  # its heartbeats until it reads REFUSED
        if session is not self.controller:
            raise FrameError(f"{f.kind.name} from a peer that is not the controller")
        now = self._clock()
        sent_at = f.sent_at
        if now - sent_at > self.settings.heartbeat_timeout or sent_at - now > FUTURE_TOLERANCE:
            stale = self.end.count_stale()
            if stale % STALE_LOG_EVERY == 1:
                log.warning(
                    "%s: refused a stale %s (sent %.0f ms ago; %d so far)",
                    self.label,
                    f.kind.name,
                    (now - sent_at) * 1e3,
                    stale,
                )
            return
        if self.lost_at is not None:
            log.warning("%s: heartbeat back after %.3f s", self.label, now - self.lost_at)
            self.lost_at = None
        self.end.heartbeat_at = max(self.end.heartbeat_at, sent_at)
        match f.kind:
            case Kind.HEARTBEAT:
                pass
            case Kind.RELEASE:
                session.released = True
                self.end.clear_motion()
                self.end.send_now()
                session.close()  # the controller waits for this: the robot is still now
            case _:
                self.end.apply(f, session.send)

    def _hello(self, session: Session, f: Frame) -> None:
        hello = f.json()
        session.pid = hello.get("pid")
        holder = self.controller
        observer = hello.get("role") == "observer"
        if hello.get("version") != PROTOCOL_VERSION:
            reason = f"protocol {hello.get('version')!r}; this link speaks {PROTOCOL_VERSION}"
        elif holder is not None and holder is not session and not observer:
            reason = f"the {self.label} is held by another live service (pid {holder.pid})"
        else:
            reason = ""
        if reason:
            log.warning("%s: refused pid %s: %s", self.label, session.pid, reason)
            session.send(json_frame(Kind.REFUSED, {"reason": reason}))
            # The peer closes on REFUSED; closing first could lose the frame (its next write
            # fails and its transport drops unread data), so only a peer that stays is closed.
            session.refused = True
            asyncio.get_running_loop().call_later(REFUSED_GRACE, session.close)
            return
        if observer:
            self.observers.add(session)
            session.send(json_frame(Kind.WELCOME, self._welcome_info("observer")))
            return
        self.controller = session
        self.end.heartbeat_at = self._clock()
        self.lost_at = None
        task = asyncio.get_running_loop().create_task(self._welcome(session))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _welcome(self, session: Session) -> None:
        if self.lowered:
            log.info("%s: standing the robot up for pid %s", self.label, session.pid)
            await self.end.stand_up()
            self.lowered = False
        if session is not self.controller:
            return
        session.send(json_frame(Kind.WELCOME, self._welcome_info("controller")))
        log.info("%s: controller pid %s attached", self.label, session.pid)

    def _welcome_info(self, role: str) -> dict[str, Any]:
        return {
            "pid": os.getpid(),
            "role": role,
            "damping": self.end.damping,
            **self.end.welcome_info(),
        }

    def on_closed(self, session: Session) -> None:
        self.observers.discard(session)
        if session is not self.controller:
            return
        self.controller = None
        now = self._clock()
        self._free_since = now
        if session.released:
            log.info("%s: controller pid %s released the link", self.label, session.pid)
            self._free_after = self.linger
            return
        self._free_after = self.exit_after
        if self.lost_at is None:
            self._lose(f"connection of pid {session.pid} closed without release", now)

    def _lose(self, why: str, now: float) -> None:
        self.end.trip(WatchdogTrip.HEARTBEAT_LOST)
        self.end.send_now()
        self.lost_at = now
        log.warning(
            "%s: %s; zero velocity, lowering in %.1f s unless it comes back",
            self.label,
            why,
            self.settings.stance_after,
        )

    def _lower(self) -> None:
        self.lowered = True
        damping = self.end.damping
        self.end.lower()
        log.warning("%s: robot lowered (%s)", self.label, "damping" if damping else "stand down")
        lost = self.controller
        if lost is not None:
            lost.send(
                json_frame(
                    Kind.REVOKED,
                    {"reason": "heartbeat lost; the link lowered the robot and took control back"},
                )
            )
            lost.refused = True  # as for REFUSED: it closes; we close after a grace
            asyncio.get_running_loop().call_later(REFUSED_GRACE, lost.close)
            self.controller = None
            self._free_since = self._clock()
            self._free_after = self.exit_after

    # link events -------------------------------------------------------------------------
    def _on_trip(self, trip: WatchdogTrip) -> None:
        # Health first: the controller's view has the trip counted when it hears of it.
        self._send_health()
        for session in self._peers():
            session.send(json_frame(Kind.TRIP, {"trip": trip.value}))

    def _on_state(self, packet: bytes, at: float) -> None:
        if at - self._last_forward < 1.0 / STATE_FORWARD_HZ:
            return
        self._last_forward = at
        self._send_health()
        frame = state_frame(at, packet)
        for session in self._peers():
            session.send(frame)

    def _peers(self) -> list[Session]:
        """The controller and the observers that read what they are sent (a peer that does
        not read gets no more until its backlog drains: the link never waits for one)."""
        peers = [] if self.controller is None else [self.controller]
        peers += self.observers
        return [p for p in peers if p.backlog <= MAX_QUEUED]

    def _send_health(self) -> None:
        self._health_sent_at = self._clock()
        peers = self._peers()
        if peers:
            frame = json_frame(Kind.HEALTH, self._health())
            for session in peers:
                session.send(frame)

    def _health(self) -> dict[str, Any]:
        data = self.end.health()
        data["heartbeat_age"] = self._clock() - self.end.heartbeat_at
        data["lowered"] = self.lowered
        data["damping"] = self.end.damping
        return data
