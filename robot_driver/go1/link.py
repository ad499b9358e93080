"""The UDP link to a Go1: receives HighState in the event loop, streams HighCmd from a thread.

Why a sender thread: the loop's timers are millisecond-granular (epoll) and anything slow in
the loop delays them, so a loop-driven 500 Hz stream measured p99 ≈ 2 ms late here, a dedicated
thread ≈ 0.5 ms. The thread is also the dead-man's switch: it stops the robot by itself when
the event loop stops ticking, the state stream goes silent, an open-ended command is not fed,
or a skill's deadline passes — none of which needs the loop to be alive.

The loop side owns decoding and the latest state (an `asyncio.DatagramProtocol` on the same
socket the thread sends from; sending and receiving on one UDP socket from two threads is safe).
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import enum
import logging
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from robot_driver.errors import LinkLostError, NotConnectedError
from robot_driver.go1.codec import (
    HighCmd,
    HighState,
    PacketError,
    PacketFault,
    decode_high_state,
    encode_high_cmd,
)
from robot_driver.go1.crc import CrcVariant
from robot_driver.go1.settings import Go1Settings

log = logging.getLogger(__name__)

#: Loop heartbeat period; well inside the default loop-stall timeout (100 ms).
HEARTBEAT_PERIOD = 0.02
#: Window for the packets-per-second figures.
RATE_WINDOW = 1.0
#: Period errors kept for benchmarks (about 3 minutes at 500 Hz).
PERIOD_SAMPLES = 100_000
#: A send error is logged the first time and then every this many times, not 500 times a second.
SEND_ERROR_LOG_EVERY = 1000
#: When the stream falls this many periods behind it resynchronises instead of bursting.
MAX_BEHIND_PERIODS = 5


class WatchdogTrip(enum.StrEnum):
    """Why the sender thread cut a motion command short."""

    LOOP_STALLED = "event loop stalled"
    STATE_SILENT = "state stream silent"
    NOT_FED = "command not fed"


@dataclass(frozen=True, slots=True)
class LinkHealth:
    """Counters and rates of the link, for dashboards and health checks."""

    sent: int
    received: int
    send_rate_hz: float
    receive_rate_hz: float
    crc_errors: int
    short_packets: int
    foreign_packets: int
    oversized_packets: int
    scrambled_crc: int
    plain_crc: int
    send_errors: int
    state_age: float | None
    watchdog_trips: int
    last_trip: str | None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, link: Go1Link) -> None:
        self._link = link

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        self._link._on_datagram(data, addr)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable and the like: the robot is not there (yet); the state age shows it.
        log.debug("go1 link: %s", exc)


class Go1Link:
    """Socket, sender thread and latest state. `Go1Driver` decides what to send."""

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
        self._heartbeat_task: asyncio.Task[None] | None = None
        self._robot: tuple[str, int] = ("", 0)
        self._on_trip: Callable[[WatchdogTrip], None] | None = None
        # What to send: written by the loop, read by the thread (reference swaps are atomic).
        self._idle = encode_high_cmd(HighCmd())
        self._damping: bytes | None = None
        self._active: bytes | None = None
        self._active_until = 0.0
        self._feed_required = False
        self._fed_at = 0.0
        self._heartbeat_at = 0.0
        # Latest state (loop side).
        self._state: HighState | None = None
        self._state_at: float | None = None
        self._state_changed = asyncio.Event()
        # Counters.
        self._sent = 0
        self._received = 0
        self._faults: collections.Counter[str] = collections.Counter()
        self._send_errors = 0
        self._trips = 0
        self._last_trip: str | None = None
        self._send_times: collections.deque[float] = collections.deque(maxlen=4000)
        self._recv_times: collections.deque[float] = collections.deque(maxlen=4000)
        self.period_errors: collections.deque[float] = collections.deque(maxlen=PERIOD_SAMPLES)

    # lifecycle ---------------------------------------------------------------------------
    @property
    def is_open(self) -> bool:
        return self._sock is not None and not self._closing.is_set()

    @property
    def local_address(self) -> tuple[str, int]:
        if self._sock is None:
            raise NotConnectedError("link is not open")
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    async def open(self, on_trip: Callable[[WatchdogTrip], None] | None = None) -> None:
        """Bind the local socket, start receiving, the heartbeat and the command stream."""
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
        self._on_trip = on_trip
        self._heartbeat_at = self._fed_at = self._clock()
        self._heartbeat_task = asyncio.create_task(self._heartbeat(), name="go1-heartbeat")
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
        """Send the idle command a few times (the robot is left still), then stop everything."""
        if self._sock is None:
            return
        self.clear_motion()
        for _ in range(still_packets):
            self.send_now()
        self._closing.set()
        if self._thread is not None:
            await asyncio.to_thread(self._thread.join)
        if self._heartbeat_task is not None:
            self._heartbeat_task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._heartbeat_task
        if self._transport is not None:
            self._transport.close()
        self._sock = None
        self._transport = None

    # what to send --------------------------------------------------------------------------
    def set_idle(self, cmd: HighCmd) -> None:
        """The command streamed when nothing else is active (stand still)."""
        self._idle = encode_high_cmd(cmd)

    def set_motion(self, cmd: HighCmd, until: float, fed: bool = False) -> None:
        """Stream `cmd` until clock() reaches `until` (then idle); `fed` requires feed() calls."""
        self._fed_at = self._clock()
        self._feed_required = fed
        self._active_until = until
        self._active = encode_high_cmd(cmd)

    def clear_motion(self) -> None:
        self._active = None

    def set_damping(self, cmd: HighCmd | None) -> None:
        """Stream `cmd` (damping) over everything else until called with None."""
        self._damping = None if cmd is None else encode_high_cmd(cmd)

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

    # state ---------------------------------------------------------------------------------
    @property
    def state(self) -> HighState | None:
        return self._state

    def state_age(self) -> float | None:
        return None if self._state_at is None else self._clock() - self._state_at

    async def wait_state(self, within: float) -> HighState:
        """The next valid HighState; LinkLostError if none arrives within `within` seconds."""
        self._state_changed.clear()
        try:
            await asyncio.wait_for(self._state_changed.wait(), within)
        except TimeoutError as exc:
            raise LinkLostError(
                f"no valid HighState from {self._robot[0]}:{self._robot[1]} in {within:g} s"
            ) from exc
        if self._state is None:
            raise LinkLostError("state stream ended")
        return self._state

    def health(self) -> LinkHealth:
        now = self._clock()
        faults = self._faults
        return LinkHealth(
            sent=self._sent,
            received=self._received,
            send_rate_hz=_rate(self._send_times, now),
            receive_rate_hz=_rate(self._recv_times, now),
            crc_errors=faults[PacketFault.BAD_CRC.value],
            short_packets=faults[PacketFault.SHORT.value],
            foreign_packets=faults[PacketFault.BAD_HEAD.value] + faults["foreign_sender"],
            oversized_packets=faults["oversized"],
            scrambled_crc=faults[CrcVariant.SCRAMBLED.value],
            plain_crc=faults[CrcVariant.PLAIN.value],
            send_errors=self._send_errors,
            state_age=self.state_age(),
            watchdog_trips=self._trips,
            last_trip=self._last_trip,
        )

    # loop side -----------------------------------------------------------------------------
    def _on_datagram(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        if (str(addr[0]), int(addr[1])) != self._robot:
            self._faults["foreign_sender"] += 1
            return
        try:
            state, info = decode_high_state(data)
        except PacketError as exc:
            self._faults[exc.fault.value] += 1
            return
        now = self._clock()
        self._faults[info.variant.value] += 1
        if info.oversized:
            self._faults["oversized"] += 1
        self._state, self._state_at = state, now
        self._received += 1
        self._recv_times.append(now)
        self._state_changed.set()

    async def _heartbeat(self) -> None:
        while True:
            self._heartbeat_at = self._clock()
            await asyncio.sleep(HEARTBEAT_PERIOD)

    def _tripped(self, trip: WatchdogTrip) -> None:
        log.warning("go1 watchdog: %s; robot stopped", trip.value)
        if self._on_trip is not None:
            self._on_trip(trip)

    # thread side ---------------------------------------------------------------------------
    def _stream(self) -> None:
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
        if now - self._heartbeat_at > self._settings.loop_stall_timeout:
            trip = WatchdogTrip.LOOP_STALLED
        elif state_age is None or state_age > self._settings.state_timeout:
            trip = WatchdogTrip.STATE_SILENT
        elif self._feed_required and now - self._fed_at > self._settings.feed_timeout:
            trip = WatchdogTrip.NOT_FED
        if trip is None:
            return active
        self._active = None
        self._trips += 1
        self._last_trip = trip.value
        loop = self._loop
        if loop is not None and not loop.is_closed():
            with contextlib.suppress(RuntimeError):
                loop.call_soon_threadsafe(self._tripped, trip)
        return self._idle

    def _send(self, now: float) -> None:
        sock = self._sock
        if sock is None:
            return
        with self._send_lock:
            packet = self._select(now)
            try:
                sock.sendto(packet, self._robot)
            except OSError as exc:
                self._send_errors += 1
                if self._send_errors % SEND_ERROR_LOG_EVERY == 1:
                    log.warning("go1 send failed (%d so far): %s", self._send_errors, exc)
                return
            self._sent += 1
            self._send_times.append(now)


def _rate(times: collections.deque[float], now: float) -> float:
    count = 0
    # tuple() copies in C under the GIL, so the sender thread's appends cannot interleave.
    for t in reversed(tuple(times)):
        if now - t > RATE_WINDOW:
            break
        count += 1
    return count / RATE_WINDOW
