"""Real-time scheduling for time-critical threads, where the OS grants it: the link's sender
thread and event loop, and the service's event loop (the stop path, `server.cli.serve`)."""

from __future__ import annotations

import logging
import os

log = logging.getLogger(__name__)


def try_realtime(
    priority: int,
    what: str = "sender thread",
    *,
    reset_on_fork: bool = False,
    logger: logging.Logger = log,
    who: str = "link",
) -> bool:
    """SCHED_FIFO for the calling thread where the OS allows it (root or CAP_SYS_NICE, or an
    RLIMIT_RTPRIO); else normal scheduling, logged once. True when granted.

    `reset_on_fork`: threads and processes the caller starts from then on get normal
    scheduling (SCHED_RESET_ON_FORK), so only this thread runs at real-time priority."""
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return False
    policy = os.SCHED_FIFO | (os.SCHED_RESET_ON_FORK if reset_on_fork else 0)
    try:
        os.sched_setscheduler(0, policy, os.sched_param(priority))
    except OSError as exc:
        logger.info("%s: no real-time priority for the %s (%s); normal scheduling", who, what, exc)
        return False
    logger.info("%s: %s at SCHED_FIFO priority %d", who, what, priority)
    return True
