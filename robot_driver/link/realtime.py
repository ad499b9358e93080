"""Real-time scheduling for the link's time-critical threads, where the OS grants it."""

from __future__ import annotations

import logging
import os

log = logging.getLogger(__name__)


def try_realtime(priority: int, what: str = "sender thread") -> None:
    """SCHED_FIFO for the calling thread where the OS allows it (root or CAP_SYS_NICE, or an
    RLIMIT_RTPRIO); else normal scheduling, logged once."""
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        log.info("link: no real-time priority for the %s (%s); normal scheduling", what, exc)
    else:
        log.info("link: %s at SCHED_FIFO priority %d", what, priority)
