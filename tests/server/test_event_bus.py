"""The event bus's back-pressure: frames give way to control events, publish never waits."""

from __future__ import annotations

import asyncio

import pytest

from server.events import (
    DecisionEvent,
    EventBus,
    FrameEvent,
    SubscriberOverflowError,
)


def frame(episode: str = "e") -> FrameEvent:
    return FrameEvent(episode_id=episode, step=0, live=True, width=1, height=1, size=3, jpeg=b"abc")


def decision(episode: str = "e", step: int = 0) -> DecisionEvent:
    return DecisionEvent(
        episode_id=episode, step=step, skill="Walk", magnitude="Small", progress=None, source="p"
    )


async def test_slow_subscriber_loses_frames_first_and_publish_never_waits() -> None:
    dropped: list[int] = []
    bus = EventBus(queue_size=8, on_dropped_frame=lambda: dropped.append(1))
    slow = bus.subscribe("e")
    other = bus.subscribe("other")
    for _ in range(10):
        bus.publish(frame())
    assert len(slow) == 4  # frames only while the queue is under half full
    for index in range(6):
        bus.publish(decision(step=index))
    assert len(slow) == 8  # two frames evicted to make room for decisions
    assert slow.dropped_frames == 8 and len(dropped) == 8
    assert len(other) == 0
    kinds = [type(await slow.get()).__name__ for _ in range(8)]
    assert kinds == ["FrameEvent"] * 2 + ["DecisionEvent"] * 6
    seqs = [e.seq for e in (bus.publish(decision()), bus.publish(decision()))]
    assert seqs == [17, 18]


async def test_subscriber_flooded_with_control_events_is_closed_as_overflowed() -> None:
    bus = EventBus(queue_size=4)
    sub = bus.subscribe("e")
    for index in range(5):
        bus.publish(decision(step=index))
    assert sub.overflowed and sub.closed
    assert not bus.has_subscribers("e")
    for _ in range(4):
        await sub.get()
    with pytest.raises(SubscriberOverflowError):
        await sub.get()


async def test_an_event_is_encoded_once_and_shared() -> None:
    bus = EventBus()
    published = bus.publish(frame())
    encoded = published.encoded()
    assert encoded is published.encoded()
    assert encoded.text == published.model_dump_json() and encoded.json == encoded.text.encode()
    assert encoded.binary is published.jpeg
    assert decision().encoded().binary is None
    bus.publish(published)  # stamped again: a new seq, so a new encoding
    again = published.encoded()
    assert again is not encoded and f'"seq":{published.seq}' in again.text


async def test_an_overflowed_subscriber_is_lost_and_counted_once() -> None:
    lost: list[int] = []
    bus = EventBus(queue_size=2, on_overflow=lambda: lost.append(1))
    sub = bus.subscribe("e")
    for index in range(3):
        bus.publish(decision(step=index))
    async with asyncio.timeout(1):
        await sub.lost()
    bus.publish(decision())
    assert lost == [1] and bus.overflowed == 1 and not bus.subscriptions("e")


async def test_publishing_touches_only_the_episode_and_catch_all_subscribers() -> None:
    bus = EventBus()
    mine, other, every = bus.subscribe("e"), bus.subscribe("other"), bus.subscribe()
    bus.publish(decision("e"))
    assert (len(mine), len(other), len(every)) == (1, 0, 1)
    assert bus.subscriptions("e") == [mine] and bus.subscriptions(None) == [every]
    other.close()
    assert bus.has_subscribers("other")  # the catch-all one still listens
    every.close()
    assert not bus.has_subscribers("other") and bus.has_subscribers("e")
