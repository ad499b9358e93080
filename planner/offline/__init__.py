"""The offline planner: a no-model baseline that judges depth and colour, tracks its own
progress and answers in the VLM-PC reply form. See docs/offline-planner.md."""

from __future__ import annotations

from planner.offline.planner import OfflinePlanner
from planner.offline.settings import OfflineSettings

__all__ = ["OfflinePlanner", "OfflineSettings"]
