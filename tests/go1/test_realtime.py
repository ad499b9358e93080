"""Real-time scheduling for one thread only: what `vlmpc serve` asks for its event loop
(`server.loop_rt_priority`) — the thread gets SCHED_FIFO where the OS grants it, the threads
and processes it starts do not, and priority 0 leaves everything as it was.

Each case runs in a thread of its own, so the test process's threads keep their scheduling.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from typing import Any

from robot_driver.link.realtime import try_realtime
from server.cli.serve import prioritise_loop
from server.settings import Settings


def in_thread(work: Any) -> Any:
    out: list[Any] = []
    thread = threading.Thread(target=lambda: out.append(work()))
    thread.start()
    thread.join(30)
    return out[0]


def policy_here() -> int:
    return os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK


def test_only_the_calling_thread_runs_at_real_time_priority() -> None:
    def work() -> tuple[bool, int, int, int]:
        granted = try_realtime(5, "test thread", reset_on_fork=True)
        child: list[int] = []
        started = threading.Thread(target=lambda: child.append(policy_here()))
        started.start()
        started.join(30)
        process = subprocess.run(
            [sys.executable, "-c", "import os; print(os.sched_getscheduler(0))"],
            capture_output=True,
            text=True,
            check=True,
            timeout=30,
        )
        return granted, policy_here(), child[0], int(process.stdout)

    granted, mine, thread_policy, process_policy = in_thread(work)
    assert mine == (os.SCHED_FIFO if granted else os.SCHED_OTHER)
    # Whatever the caller got, what it starts runs at normal scheduling.
    assert thread_policy == os.SCHED_OTHER and process_policy == os.SCHED_OTHER
    assert policy_here() == os.SCHED_OTHER  # this thread was never touched


def test_priority_zero_leaves_the_loop_at_normal_scheduling() -> None:
    settings = Settings(server={"loop_rt_priority": 0})
    assert in_thread(lambda: (prioritise_loop(settings), policy_here())) == (
        False,
        os.SCHED_OTHER,
    )
    assert Settings().server.loop_rt_priority == 5
