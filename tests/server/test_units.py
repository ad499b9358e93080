"""The event bus's back-pressure, the state table, settings sources and the token file."""

from __future__ import annotations

import stat
from pathlib import Path

import pytest

from server.api.services import load_or_create_token
from server.api.static import inject_token
from server.errors import InvalidTransitionError
from server.events import (
    DecisionEvent,
    EventBus,
    FrameEvent,
    SubscriberOverflowError,
)
from server.settings import Settings
from server.state import TRANSITIONS, EpisodeState, check_transition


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


def test_state_table() -> None:
    assert check_transition(EpisodeState.RUNNING, EpisodeState.PAUSED) is EpisodeState.PAUSED
    assert EpisodeState.RUNNING in TRANSITIONS[EpisodeState.PAUSED]
    for terminal in (EpisodeState.SUCCEEDED, EpisodeState.STOPPED, EpisodeState.INTERRUPTED):
        assert terminal.terminal and not TRANSITIONS[terminal]
        with pytest.raises(InvalidTransitionError, match="cannot become running"):
            check_transition(terminal, EpisodeState.RUNNING)
    with pytest.raises(InvalidTransitionError):
        check_transition(EpisodeState.CREATED, EpisodeState.PAUSED)


def test_settings_from_env_nested_and_toml(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    config = tmp_path / "vlmpc.toml"
    config.write_text(
        '[server]\nport = 9100\ncors_origins = ["http://a.example"]\n'
        '[runner]\nbudget_s = 40\n[models]\nopenai_api_key = "sk-secret-from-file"\n'
    )
    monkeypatch.setenv("VLMPC_CONFIG", str(config))
    monkeypatch.setenv("VLMPC_RUNNER__BUDGET_S", "55")
    monkeypatch.setenv("VLMPC_TOKEN", "tok-from-env")
    settings = Settings()
    assert settings.server.port == 9100
    assert settings.server.host == "127.0.0.1"
    assert settings.server.cors_origins == ["http://a.example"]
    assert settings.runner.budget_s == 55.0  # environment beats the file
    assert settings.token is not None and settings.token.get_secret_value() == "tok-from-env"
    shown = repr(settings) + str(settings.model_dump())
    assert "sk-secret-from-file" not in shown and "tok-from-env" not in shown
    assert settings.resolved_database_url.startswith("sqlite+aiosqlite:///")


def test_token_file_is_created_once_and_private(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "d")
    first = load_or_create_token(settings)
    assert len(first) >= 32
    path = tmp_path / "d" / "token"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert load_or_create_token(settings) == first
    assert load_or_create_token(Settings(data_dir=tmp_path / "d", token="given")) == "given"


def test_token_goes_into_the_page_head() -> None:
    page = inject_token("<html><head><title>x</title></head><body></body></html>", 'a"b')
    assert '<meta name="vlmpc-token" content="a&quot;b"></head>' in page
