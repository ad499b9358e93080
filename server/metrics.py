"""Prometheus metrics of one service instance (its own registry, so tests can run several)."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest
from prometheus_client.exposition import CONTENT_TYPE_LATEST

__all__ = ["CONTENT_TYPE_LATEST", "Metrics"]


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.steps = Counter(
            "vlmpc_steps_total",
            "Steps recorded, by robot, method and kind (motion / no_motion).",
            ["robot", "method", "kind"],
            registry=self.registry,
        )
        self.model_latency = Histogram(
            "vlmpc_decision_latency_seconds",
            "Time the planner took per decision (model calls and re-asks included).",
            ["robot", "method"],
            buckets=(0.005, 0.02, 0.1, 0.5, 1, 2, 5, 10, 30, 60),
            registry=self.registry,
        )
        self.tokens = Counter(
            "vlmpc_tokens_total",
            "Model tokens used, by kind (prompt / completion).",
            ["kind"],
            registry=self.registry,
        )
        self.episodes = Counter(
            "vlmpc_episodes_total",
            "Episodes that ended, by robot and outcome state.",
            ["robot", "outcome"],
            registry=self.registry,
        )
        self.active = Gauge(
            "vlmpc_active_episodes", "Episodes running or paused now.", registry=self.registry
        )
        self.dropped_frames = Counter(
            "vlmpc_dropped_frames_total",
            "Frames a slow watcher did not get.",
            registry=self.registry,
        )
        self.dropped_watchers = Counter(
            "vlmpc_dropped_watchers_total",
            "Watchers closed because their queue overflowed (they reconnect for a snapshot).",
            registry=self.registry,
        )

    def render(self) -> bytes:
        return generate_latest(self.registry)
