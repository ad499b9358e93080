"""A robot's link as the service sees it: a client of the robot's link process.

The command stream, the state receiver, the watchdog and the last clamp run in their own OS
process (`server.py`), so the service's event loop carries no hard real-time duty and its death
or stall stops the robot (see server.py for the heartbeat rules). `open()` attaches to the
process serving this robot, or starts one (`link_spawn`). A robot's link (`Go1Link`,
`Go2Link`) subclasses `LinkClient` with what it sends and how its state decodes.

A heartbeat goes out every `HEARTBEAT_PERIOD` from this event loop (and every command counts
as one; heartbeat.py). The link process's death is seen at once (its socket closes), a link
that stops answering within `LINK_SILENT_TIMEOUT`; either calls `on_lost` with a
LinkLostError. Reaching (or starting) the process is starter.py's job, holding what it
forwards inbox.py's.
"""

from __future__ import annotations

import abc
import asyncio
import contextlib
import logging
import os
import time
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from robot_driver.errors import LinkBusyError, LinkLostError, NotConnectedError
from robot_driver.link.end import WatchdogTrip
from robot_driver.link.frames import (
    PROTOCOL_VERSION,
    CmdValues,
    Frame,
    FrameError,
    Kind,
    cmd_frame,
    flag_frame,
    json_frame,
    motion_frame,
    parse_floats,
    stamp_frame,
)
from robot_driver.link.heartbeat import Heartbeat
from robot_driver.link.inbox import LinkInbox
from robot_driver.link.process import socket_path_for
from robot_driver.link.settings import LinkSettings
from robot_driver.link.starter import LinkStarter
from robot_driver.link.stream import StreamClient

T = TypeVar("T")
H = TypeVar("H")

log = logging.getLogger(__name__)

#: Waiting for WELCOME (a lowered robot is stood up first, ~1.5 s).
WELCOME_TIMEOUT = 5.0
#: Attaching again when a link closes on us before WELCOME (it was just exiting).
ATTACH_ATTEMPTS = 2
#: How long close() waits for the link to confirm the release.
RELEASE_TIMEOUT = 1.0
MAY_STILL_MOVE = "the robot may still be moving until its firmware's command timeout stops it"
#: Stand-still commands sent at once before a release.
STILL_PACKETS = 5


class _ClosedBeforeWelcome(LinkLostError):
    """The link closed a connection it had not welcomed (it was exiting)."""


class LinkClient(abc.ABC, Generic[T, H]):
    """A controller's connection to the link process of one robot; `T` its decoded state,
    `H` its health figures. Subclasses say what the robot's link is:
    `label` ("Go1"), `module` (the link process to start), `hint` (how to start one by hand),
    and `_decode` / `_health_of` / `_leave_still`."""

    label = "robot"
    module = ""
    hint = ""

    def __init__(self, settings: LinkSettings, clock: Callable[[], float] = time.monotonic) -> None:
        self._settings = settings
        self._clock = clock
        self.socket_path = socket_path_for(settings)
        self._starter = LinkStarter(
            settings,
            self.socket_path,
            clock,
            module=self.module,
            label=self.label,
            hint=self.hint,
        )
        self._transport: asyncio.Transport | None = None
        self._heartbeat = Heartbeat(clock)
        self._on_trip: Callable[[WatchdogTrip], None] | None = None
        self._on_lost: Callable[[LinkLostError], None] | None = None
        self._welcome: asyncio.Future[dict[str, Any]] | None = None
        self._released: asyncio.Future[None] | None = None
        self._periods: asyncio.Future[list[float]] | None = None
        self._info: dict[str, Any] = {}
        self._lost: LinkLostError | None = None
        self._releasing = False
        self.observing = False
        # What the link streams, as far as this side knows.
        self._motion_until = 0.0
        self._damping = False
        # Latest state and health from the link.
        self._inbox: LinkInbox[T, H] = LinkInbox(clock, self._decode, self._health_of)
        #: Seconds between consecutive heartbeats (how late this event loop ran), for benches.
        self.heartbeat_gaps = self._heartbeat.gaps

    # lifecycle ---------------------------------------------------------------------------
    @property
    def is_open(self) -> bool:
        return self._transport is not None and self._lost is None

    @property
    def pid(self) -> int | None:
        """The link process's pid (from its WELCOME)."""
        pid = self._info.get("pid")
        return int(pid) if pid is not None else None

    @property
    def info(self) -> dict[str, Any]:
        """What the link's WELCOME said of the robot (robot_driver/link/end.py welcome_info)."""
        return dict(self._info)

    @property
    def damping_on_attach(self) -> bool:
        """The link was in damping (an e-stop by an earlier controller) when we attached."""
        return bool(self._info.get("damping", False))

    @property
    def lost(self) -> LinkLostError | None:
        return self._lost

    async def open(
        self,
        on_trip: Callable[[WatchdogTrip], None] | None = None,
        on_lost: Callable[[LinkLostError], None] | None = None,
        *,
        observe: bool = False,
    ) -> None:
        """Attach to this robot's link process (starting one if allowed) and take control.

        LinkBusyError when another live service holds it; LinkLostError when none can be had.
        `observe`: watch only (states, health; any command raises), next to a controller.
        """
        if self._transport is not None:
            return
        self._on_trip, self._on_lost = on_trip, on_lost
        self.observing = observe
        for attempt in range(ATTACH_ATTEMPTS):
            try:
                await self._attach(observe)
                break
            except _ClosedBeforeWelcome:
                # It was exiting (its linger ran out) as we knocked: the next one starts anew.
                if attempt == ATTACH_ATTEMPTS - 1:
                    raise
        log.info(
            "%s: %s link process %s at %s",
            self.label.lower(),
            "watching" if observe else "controlling",
            self.pid,
            self.socket_path,
        )

    async def _attach(self, observe: bool) -> None:
        self._lost = None
        self._info = {}
        self._releasing = False
        loop = asyncio.get_running_loop()
        self._transport = await self._starter.connect(lambda: StreamClient(self))
        self._welcome = loop.create_future()
        hello: dict[str, Any] = {"pid": os.getpid(), "version": PROTOCOL_VERSION}
        if observe:
            hello["role"] = "observer"
        self._write(json_frame(Kind.HELLO, hello))
        self._heartbeat.heard()
        # Beating from HELLO on: the link counts us as its controller from then.
        self._heartbeat.start(
            lambda: self._transport is not None and self._lost is None, self._beat, self._silent
        )
        try:
            try:
                welcome = asyncio.shield(self._welcome)
                self._info = await asyncio.wait_for(welcome, WELCOME_TIMEOUT)
            except TimeoutError as exc:
                raise LinkLostError(
                    f"the {self.label} link at {self.socket_path} did not answer in "
                    f"{WELCOME_TIMEOUT:g} s"
                ) from exc
        except BaseException:
            self._drop()
            await self._heartbeat.stop()
            raise

    async def close(self) -> None:
        """Leave the robot still (`_leave_still`), release the link, disconnect.

        Returns when the link has confirmed the release (it closes the connection after its
        last still packet), or after RELEASE_TIMEOUT.
        """
        if self._transport is None:
            return
        if self._lost is None and not self.observing:
            self._leave_still()
            self._releasing = True
            self._released = asyncio.get_running_loop().create_future()
            self._write(stamp_frame(Kind.RELEASE, self._clock()))
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(asyncio.shield(self._released), RELEASE_TIMEOUT)
        self._drop()
        await self._heartbeat.stop()

    def _drop(self) -> None:
        transport, self._transport = self._transport, None
        if transport is not None:
            transport.close()
        self._inbox.changed.set()

    # what to send --------------------------------------------------------------------------
    def _leave_still(self) -> None:
        """What goes out before RELEASE so the robot is still: the motion cleared, sent at once
        a few times (a lost packet must not leave the robot moving)."""
        self.clear_motion()
        for _ in range(STILL_PACKETS):
            self.send_now()

    def set_idle_values(self, values: CmdValues) -> None:
        """The command streamed when nothing else is active (zero velocity is enforced)."""
        self._write(cmd_frame(self._clock(), values))

    def set_motion_values(self, values: CmdValues, until: float, fed: bool = False) -> None:
        """Stream `values` until clock() reaches `until` (then idle); `fed` needs feed() calls."""
        self._motion_until = until
        self._write(motion_frame(self._clock(), values, until, fed))

    def clear_motion(self) -> None:
        self._motion_until = 0.0
        self._write(stamp_frame(Kind.CLEAR, self._clock()))

    def damp(self, on: bool) -> None:
        """Damping (the robot's e-stop) over everything else until called with False."""
        self._damping = on
        self._write(flag_frame(Kind.DAMPING, self._clock(), on))

    def feed(self) -> None:
        self._write(stamp_frame(Kind.FEED, self._clock()))

    @property
    def moving(self) -> bool:
        return not self._damping and self._lost is None and self._clock() < self._motion_until

    def send_now(self) -> None:
        """The link sends the selected command at once (stop must not wait for a tick)."""
        self._write(stamp_frame(Kind.SEND_NOW, self._clock()))

    def _write(self, data: bytes) -> None:
        if self.observing and data[4] != Kind.HELLO:
            raise NotConnectedError("an observing link cannot command the robot")
        transport = self._transport
        if transport is not None and not transport.is_closing():
            transport.write(data)

    # state ---------------------------------------------------------------------------------
    @property
    def state(self) -> T | None:
        """The newest state the link forwarded, decoded."""
        return self._inbox.state

    def state_age(self) -> float | None:
        """Seconds since the link received the newest state (one clock for both processes)."""
        return self._inbox.state_age()

    async def wait_state(self, within: float) -> T:
        """The next valid state; LinkLostError if none arrives within `within` seconds."""
        self._inbox.changed.clear()
        try:
            await asyncio.wait_for(self._inbox.changed.wait(), within)
        except TimeoutError as exc:
            raise LinkLostError(f"{self._no_state()} in {within:g} s") from exc
        if self._lost is not None:
            raise self._lost
        state = self.state
        if state is None:
            raise LinkLostError("state stream ended")
        return state

    def health(self) -> H:
        """The link process's counters and rates (≤ 0.1 s old), with the state age as of now."""
        return self._inbox.health()

    def link_figures(self) -> dict[str, Any]:
        """The newest HEALTH frame as the link sent it (heartbeat age, lowered, damping)."""
        return self._inbox.health_data()

    # what the robot's subclass says ----------------------------------------------------------
    @abc.abstractmethod
    def _decode(self, packet: bytes) -> T:
        """The state the link forwarded, from its bytes."""

    @abc.abstractmethod
    def _health_of(self, data: dict[str, Any]) -> H:
        """The health figures of a HEALTH frame's dict (empty before the first one)."""

    def _no_state(self) -> str:
        return f"no valid state from the {self.label}"

    def _on_other(self, f: Frame) -> None:
        """A frame kind only this robot's link sends (Go2: CALL_REPLY)."""
        raise FrameError(f"{f.kind.name} is not a link frame")

    async def period_errors(self, clear: bool = False) -> list[float]:
        """The sender's period errors (seconds late against its schedule) kept so far."""
        if self._transport is None:
            raise NotConnectedError("link is not open")
        self._periods = asyncio.get_running_loop().create_future()
        self._write(flag_frame(Kind.PERIODS, self._clock(), clear))
        return await asyncio.wait_for(self._periods, WELCOME_TIMEOUT)

    # from the link ---------------------------------------------------------------------------
    def _on_frame(self, f: Frame) -> None:
        self._heartbeat.heard()
        match f.kind:
            case Kind.STATE:
                self._inbox.on_state(f)
            case Kind.HEALTH:
                self._inbox.on_health(f)
            case Kind.TRIP:
                trip = WatchdogTrip(f.json()["trip"])
                self._motion_until = 0.0
                if self._on_trip is not None:
                    self._on_trip(trip)
            case Kind.WELCOME:
                self._info = f.json()
                if self._welcome is not None and not self._welcome.done():
                    self._welcome.set_result(self._info)
            case Kind.REFUSED:
                error = LinkBusyError(str(f.json().get("reason", "refused")))
                if self._welcome is not None and not self._welcome.done():
                    self._welcome.set_exception(error)
            case Kind.REVOKED:
                self._lose(f"the {self.label} link took control back: {f.json().get('reason')}")
            case Kind.PERIODS_REPLY:
                if self._periods is not None and not self._periods.done():
                    self._periods.set_result(parse_floats(f))
            case _:
                self._on_other(f)

    def _on_closed(self, client: StreamClient) -> None:
        if client.transport is not self._transport:
            return  # a connection we dropped ourselves
        if self._releasing:
            if self._released is not None and not self._released.done():
                self._released.set_result(None)
            return
        if self._welcome is not None and not self._welcome.done():
            self._welcome.set_exception(
                _ClosedBeforeWelcome(
                    f"the {self.label} link at {self.socket_path} closed the connection"
                )
            )
        if not self._info:
            return  # refused or never welcomed: open() reports it
        self._lose(
            f"the {self.label} link process{self._who()} died{self._exit()}; {MAY_STILL_MOVE}"
        )

    def _who(self) -> str:
        return "" if self.pid is None else f" (pid {self.pid})"

    def _exit(self) -> str:
        return self._starter.exit_note(self.pid)

    def _lose(self, reason: str) -> None:
        if self._lost is not None or self._releasing:
            return
        log.error("%s: %s", self.label.lower(), reason)
        self._lost = LinkLostError(reason)
        self._motion_until = 0.0
        self._drop()
        if self._periods is not None and not self._periods.done():
            self._periods.set_exception(self._lost)
        if self._on_lost is not None:
            self._on_lost(self._lost)

    def _beat(self, now: float) -> None:
        if not self.observing:
            self._write(stamp_frame(Kind.HEARTBEAT, now))

    def _silent(self, seconds: float) -> None:
        self._lose(
            f"the {self.label} link process{self._who()} stopped answering for {seconds:.2f} s; "
            f"{MAY_STILL_MOVE}"
        )
