"""One Cyclone DDS participant on one network interface, with readers that hand samples to asyncio.

The Go2 talks DDS on its wired interface (domain 0); its emulator and the tests talk it on `lo`
in a domain of their own. `dds_config(interface)` is the Cyclone configuration both use: only
that interface, for discovery and data, with its multicast as Cyclone's "default" (on `lo`
that stays on this host; Unitree's SDK, `ChannelFactoryInitialize(domain, "lo")`, announces
its participants there, so a configuration with multicast off would never discover it), and
`127.0.0.1` as a unicast peer on loopback besides. No trace file.

`DdsNode` owns a `DomainParticipant` in a `Domain` it shares with the process's other nodes in
that domain (Cyclone takes one configuration per domain id and process; one process can hold
nodes in several domains, as a test worker does, and an emulator and a client in one).
Readers deliver on Cyclone's listener thread; `reader(..., on_sample)` moves each sample onto
the event loop with `call_soon_threadsafe`, so handlers run where the rest of the emulator or
driver state lives and need no locks. Request readers keep a deep history: with Cyclone's
default of one sample, a StopMove that arrives right behind a Move could be overwritten before
the listener takes it.
"""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import Callable
from typing import Any, TypeVar

from cyclonedds.core import DDSException, Entity, Listener
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

log = logging.getLogger(__name__)

T = TypeVar("T", bound=IdlStruct)

#: Highest domain id the default port mapping allows (7400 + 250 * id must stay below 65536).
MAX_DOMAIN_ID = 232
#: Samples a reader keeps before the oldest is overwritten (requests must not be lost).
READER_DEPTH = 64


def dds_config(interface: str = "lo") -> str:
    """A Cyclone DDS XML configuration that uses only `interface` (discovery and data)."""
    peers = '<Peers><Peer address="127.0.0.1"/></Peers>' if interface in ("lo", "lo0") else ""
    return (
        '<?xml version="1.0" encoding="UTF-8" ?><CycloneDDS><Domain Id="any"><General>'
        f'<Interfaces><NetworkInterface name="{interface}" multicast="default"/></Interfaces>'
        "</General>"
        f"<Discovery><ParticipantIndex>auto</ParticipantIndex>{peers}</Discovery>"
        "</Domain></CycloneDDS>"
    )


class DdsNode:
    """A participant in `domain` on `interface`; `close()` deletes every entity it made."""

    def __init__(self, domain: int, interface: str = "lo") -> None:
        if not 0 <= domain <= MAX_DOMAIN_ID:
            raise ValueError(f"DDS domain id {domain} outside 0..{MAX_DOMAIN_ID}")
        self.domain_id, self.interface = domain, interface
        self._domain: Domain | None = _open_domain(domain, interface)
        try:
            self.participant: DomainParticipant | None = DomainParticipant(domain)
        except BaseException:
            _release_domain(domain)
            raise
        self._topics: dict[str, Topic[Any]] = {}
        self._entities: list[DataReader[Any] | DataWriter[Any]] = []
        log.info("DDS participant in domain %d on %s", domain, interface)

    def _live(self) -> DomainParticipant:
        if self.participant is None:
            raise RuntimeError("DDS node closed")
        return self.participant

    def _topic(self, name: str, datatype: type[T]) -> Topic[T]:
        topic = self._topics.get(name)
        if topic is None:
            topic = self._topics[name] = Topic(self._live(), name, datatype)
        return topic

    def writer(
        self, name: str, datatype: type[T], on_matched: Callable[[int], None] | None = None
    ) -> DataWriter[T]:
        """A writer on topic `name` with the default QoS (reliable, volatile), as the SDK's.

        `on_matched(n)` is called on Cyclone's listener thread whenever the number of matched
        readers changes (a sample written before a reader matched is not delivered to it)."""
        topic = self._topic(name, datatype)
        listener = None
        if on_matched is not None:
            callback = on_matched

            def matched(_writer: DataWriter[T], status: Any) -> None:
                callback(int(status.current_count))

            listener = Listener(on_publication_matched=matched)
        writer: DataWriter[T] = DataWriter(self._live(), topic, listener=listener)
        self._entities.append(writer)
        return writer

    def reader(
        self,
        name: str,
        datatype: type[T],
        on_sample: Callable[[T], None],
        loop: asyncio.AbstractEventLoop,
        depth: int = READER_DEPTH,
    ) -> DataReader[T]:
        """A reader on `name` whose samples are handed to `on_sample` on `loop`, in order."""

        def available(reader: DataReader[T] | None) -> None:
            # Cyclone's listener thread: take everything, hand it over, never block or raise
            # here (an exception would only be printed by ctypes). `reader` is None when the
            # reader is being deleted while this call was already on its way.
            if reader is None:
                return
            try:
                samples = reader.take(depth)
            except DDSException as exc:
                log.debug("DDS reader on %s: take failed while closing: %s", name, exc)
                return
            for sample in samples:
                if isinstance(sample, InvalidSample):
                    continue
                try:
                    loop.call_soon_threadsafe(on_sample, sample)
                except RuntimeError:  # the loop closed under us: nobody to hand it to
                    return

        topic = self._topic(name, datatype)
        qos = Qos(Policy.History.KeepLast(depth))
        reader: DataReader[T] = DataReader(
            self._live(), topic, qos, Listener(on_data_available=available)
        )
        self._entities.append(reader)
        return reader

    def close(self) -> None:
        """Delete readers and writers (Cyclone waits for a running listener), topics, the
        participant and the domain, in that order; a second call does nothing."""
        for endpoint in self._entities:
            if isinstance(endpoint, DataReader):
                endpoint.set_listener(None)  # no new callbacks from here on
        entities: list[Entity] = [*reversed(self._entities), *self._topics.values()]
        if self.participant is not None:
            entities.append(self.participant)
        domain, self._domain = self._domain, None
        self._entities, self._topics = [], {}
        self.participant = None
        for entity in entities:
            _delete(entity)
        if domain is not None:
            _release_domain(self.domain_id)


#: Domains this process has created: id -> (the Domain, its interface, nodes using it). Cyclone
#: takes one configuration per domain id and process; a second `Domain(id)` fails.
_domains: dict[int, tuple[Domain, str, int]] = {}
_domains_lock = threading.Lock()


def _open_domain(domain: int, interface: str) -> Domain:
    with _domains_lock:
        held = _domains.get(domain)
        if held is None:
            created = Domain(domain, dds_config(interface))
            _domains[domain] = (created, interface, 1)
            return created
        existing, on, users = held
        if on != interface:
            raise ValueError(f"DDS domain {domain} is already open on {on}, not {interface}")
        _domains[domain] = (existing, on, users + 1)
        return existing


def _release_domain(domain: int) -> None:
    with _domains_lock:
        existing, on, users = _domains[domain]
        if users > 1:
            _domains[domain] = (existing, on, users - 1)
            return
        del _domains[domain]
    _delete(existing)


def _delete(entity: Entity) -> None:
    """Delete a Cyclone entity now. cyclonedds deletes one when its Python object is collected
    (`Entity.__del__`, which forgets it first, so a later collection does nothing); children
    left to the collector after their parent was deleted would fail in `__del__`."""
    entity.__del__()
