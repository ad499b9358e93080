"""The UDP end of the Go1 link, inside the link process: a 500 Hz sender thread, the state
receiver and the watchdog.

Why a sender thread: the loop's timers are millisecond-granular (epoll) and anything slow in
the loop delays them; a dedicated thread keeps the 2 ms schedule. The thread is also the
dead-man's switch: it stops the robot by itself when the service's heartbeat goes stale, the
state stream goes silent, an open-ended command is not fed, or a skill's deadline passes —
none of which needs any event loop to be alive.

Received HighStates are only checked (length, head, CRC, sender), not decoded: the checked
bytes go to `on_state`, which forwards them to the service; `state` decodes on demand. The
counts and the health figures are link_health.py's.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import math
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from robot_driver.errors import LinkLostError, NotConnectedError
from robot_driver.go1.codec import (
    HighCmd,
    HighState,
    Mode,
    PacketError,
    check_high_state,
    decoded_state,
    encode_high_cmd,
)
from robot_driver.go1.limits import clamp_high_cmd
from robot_driver.go1.link_health import LinkCounters, LinkHealth, WatchdogTrip
from robot_driver.go1.settings import Go1Settings
from robot_driver.link.realtime import try_realtime

log = logging.getLogger(__name__)

#: Period errors kept for benchmarks (about 3 minutes at 500 Hz).
PERIOD_SAMPLES = 100_000
#: A send error is logged the first time and then every this many times, not 500 times a second.
SEND_ERROR_LOG_EVERY = 1000
#: When the stream falls this many periods behind it resynchronises instead of bursting.
MAX_BEHIND_PERIODS = 5


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, link: UdpLink) -> None:
        self._link = link

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        self._link._on_datagram(data, addr)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable and the like: the robot is not there (yet); the state age shows it.
        log.debug("go1 link: %s", exc)


class UdpLink:
    """Socket, sender thread and latest state. The link server decides what to send."""

    def __init__(self, settings: Go1Settings, clock: Callable[[], float] = time.monotonic) -> None:
        self._settings = settings
        self._clock = clock
        self._period = 1.0 / settings.rate_hz
        self._sock: socket.socket | None = None
        self._transport: asyncio.DatagramTransport | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._closing = threading.Event()
        self._send_lock = threading.Lock()
        self._robot: tuple[str, int] = ("", 0)
        self._on_trip: Callable[[WatchdogTrip], None] | None = None
        self._on_state: Callable[[bytes, float], None] | None = None
        # What to send: written by the loop, read by the thread (reference swaps are atomic).
        self._idle_cmd = HighCmd()
        self._idle = encode_high_cmd(self._idle_cmd)
        self._damping: bytes | None = None
        self._active: bytes | None = None
        self._active_until = 0.0
        self._feed_required = False
        self._fed_at = 0.0
        #: The newest heartbeat's own stamp (when the service sent it, not when it arrived).
        self.heartbeat_at = -math.inf
        # Latest state.
        self._packet: bytes | None = None
        self._state_at: float | None = None
        self.counters = LinkCounters()
        self.period_errors: collections.deque[float] = collections.deque(maxlen=PERIOD_SAMPLES)

    # lifecycle ---------------------------------------------------------------------------
    @property
    def local_address(self) -> tuple[str, int]:
        if self._sock is None:
            raise NotConnectedError("link is not open")
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    @property
    def robot(self) -> tuple[str, int]:
        return self._robot

    async def open(
        self,
        on_trip: Callable[[WatchdogTrip], None] | None = None,
        on_state: Callable[[bytes, float], None] | None = None,
    ) -> None:
        """Bind the local socket, start receiving and the command stream (idle: mode 0)."""
        if self._sock is not None:
            return
        loop = asyncio.get_running_loop()
        host, port = self._settings.robot_address()
        infos = await loop.getaddrinfo(host, port, family=socket.AF_INET, type=socket.SOCK_DGRAM)
        if not infos:
            raise LinkLostError(f"cannot resolve robot address {host}:{port}")
        addr = infos[0][4]
        self._robot = (str(addr[0]), int(addr[1]))
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.setblocking(False)
            sock.bind((self._settings.local_host, self._settings.local_port))
            transport, _ = await loop.create_datagram_endpoint(lambda: _Protocol(self), sock=sock)
        except BaseException:
            sock.close()
            raise
        self._sock, self._transport, self._loop = sock, transport, loop
        self._on_trip, self._on_state = on_trip, on_state
        self._thread = threading.Thread(target=self._stream, name="go1-command-stream")
        self._thread.daemon = True
        self._thread.start()
        log.info(
            "go1 link %s:%d -> %s:%d at %.0f Hz",
            *self.local_address,
            *self._robot,
            self._settings.rate_hz,
        )

    async def close(self, still_packets: int = 5) -> None:
        """Send the current still command a few times, then stop everything."""
        if self._sock is None:
            return
        self.clear_motion()
        for _ in range(still_packets):
            self.send_now()
        self._closing.set()
        if self._thread is not None:
            await asyncio.to_thread(self._thread.join)
        if self._transport is not None:
            self._transport.close()
        self._sock = None
        self._transport = None

    # what to send --------------------------------------------------------------------------
    @property
    def idle_cmd(self) -> HighCmd:
        return self._idle_cmd

    def set_idle(self, cmd: HighCmd) -> None:
        """The command streamed when nothing else is active; its velocity is forced to zero."""
        still = replace(cmd, velocity=(0.0, 0.0), yaw_speed=0.0)
        self._idle_cmd = self._clamped(still)
        self._idle = encode_high_cmd(self._idle_cmd)

    def set_motion(self, cmd: HighCmd, until: float, fed: bool = False) -> None:
        """Stream `cmd` (clamped) until clock() reaches `until`; `fed` requires feed() calls."""
        self._fed_at = self._clock()
        self._feed_required = fed
        self._active_until = until
        self._active = encode_high_cmd(self._clamped(cmd))

    def clear_motion(self) -> None:
        self._active = None

    def set_damping(self, on: bool) -> None:
        """Stream damping (mode 7) over everything else while on."""
        self._damping = encode_high_cmd(HighCmd(mode=Mode.DAMPING)) if on else None

    @property
    def damping(self) -> bool:
        return self._damping is not None

    def feed(self) -> None:
        self._fed_at = self._clock()

    @property
    def moving(self) -> bool:
        return self._damping is None and self._active is not None

    def send_now(self) -> None:
        """Send the currently selected packet immediately (stop must not wait for a tick)."""
        if self._sock is None:
            return
        self._send(self._clock())

    def _clamped(self, cmd: HighCmd) -> HighCmd:
        applied, changed = clamp_high_cmd(cmd, self._settings.limits)
        if changed:
            log.warning("go1 link: command clamped to its limits: %s", ", ".join(changed))
        return applied

    # state ---------------------------------------------------------------------------------
    @property
    def state(self) -> HighState | None:
        """The newest valid HighState, decoded on demand."""
        return None if self._packet is None else decoded_state(self._packet)

    @property
    def state_at(self) -> float | None:
        return self._state_at

    def health(self) -> LinkHealth:
        return self.counters.health(self._clock(), self._state_at)

    # loop side -----------------------------------------------------------------------------
    def _on_datagram(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        counts = self.counters
        if (str(addr[0]), int(addr[1])) != self._robot:
            counts.faults["foreign_sender"] += 1
            return
        try:
            info = check_high_state(data)
        except PacketError as exc:
            counts.faults[exc.fault.value] += 1
            return
        now = self._clock()
        counts.faults[info.variant.value] += 1
        if info.oversized:
            counts.faults["oversized"] += 1
        self._packet, self._state_at = data, now
        counts.received += 1
        counts.recv_times.append(now)
        if self._on_state is not None:
            self._on_state(data, now)

    def _tripped(self, trip: WatchdogTrip) -> None:
        log.warning("go1 watchdog: %s; robot stopped", trip.value)
        if self._on_trip is not None:
            self._on_trip(trip)

    # thread side ---------------------------------------------------------------------------
    def _stream(self) -> None:
        try_realtime(self._settings.link_rt_priority)
        next_at = self._clock()
        while not self._closing.is_set():
            now = self._clock()
            if next_at > now:
                self._closing.wait(next_at - now)
                continue
            self.period_errors.append(now - next_at)
            self._send(now)
            next_at += self._period
            if now - next_at > MAX_BEHIND_PERIODS * self._period:
                next_at = now + self._period

    def _select(self, now: float) -> bytes:
        if self._damping is not None:
            return self._damping
        active = self._active
        if active is None:
            return self._idle
        trip: WatchdogTrip | None = None
        state_age = None if self._state_at is None else now - self._state_at
        if now >= self._active_until:
            self._active = None
            return self._idle
        if now - self.heartbeat_at > self._settings.heartbeat_timeout:
            trip = WatchdogTrip.HEARTBEAT_LOST
        elif state_age is None or state_age > self._settings.state_timeout:
            trip = WatchdogTrip.STATE_SILENT
        elif self._feed_required and now - self._fed_at > self._settings.feed_timeout:
            trip = WatchdogTrip.NOT_FED
        if trip is None:
            return active
        self._trip(trip)
        return self._idle

    def trip(self, trip: WatchdogTrip) -> None:
        """Cut the motion short now (from the loop); counted and reported if one was active."""
        with self._send_lock:
            if self._active is not None:
                self._trip(trip)

    def _trip(self, trip: WatchdogTrip) -> None:
        self._active = None
        self.counters.trips += 1
        self.counters.last_trip = trip.value
        loop = self._loop
        if loop is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(self._tripped, trip)
            except RuntimeError:
                log.debug("go1 link: loop closed before the trip could be reported")

    def _send(self, now: float) -> None:
        sock = self._sock
        if sock is None:
            return
        with self._send_lock:
            packet = self._select(now)
            try:
                sock.sendto(packet, self._robot)
            except OSError as exc:
                counts = self.counters
                counts.send_errors += 1
                if counts.send_errors % SEND_ERROR_LOG_EVERY == 1:
                    log.warning("go1 send failed (%d so far): %s", counts.send_errors, exc)
                return
            self.counters.sent += 1
            self.counters.send_times.append(now)
