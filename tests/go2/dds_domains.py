"""A DDS domain id of its own for each test, across xdist workers and other test runs.

Participants in one domain on `lo` discover each other, so two tests (two xdist workers, or a
colleague's run in another checkout on the same machine) must never share one. Each id is
taken by an exclusive `flock` on a file under the temp folder, held while the test runs; the
kernel releases it if the process dies. Ids start above the emulator's default (42) and
Unitree's (0, 1).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from robot_driver.go2.dds import MAX_DOMAIN_ID

FIRST_TEST_DOMAIN = 100
LOCK_DIR = Path(tempfile.gettempdir()) / "vlmpc-dds-domains"


@contextlib.contextmanager
def free_domain() -> Iterator[int]:
    """A domain id nobody else on this machine holds, until the block ends."""
    LOCK_DIR.mkdir(exist_ok=True)
    span = MAX_DOMAIN_ID - FIRST_TEST_DOMAIN + 1
    start = os.getpid() % span  # workers start apart, so they seldom try the same ids
    for i in range(span):
        domain = FIRST_TEST_DOMAIN + (start + i) % span
        fd = os.open(LOCK_DIR / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        try:
            yield domain
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        return
    raise RuntimeError(f"every DDS test domain {FIRST_TEST_DOMAIN}..{MAX_DOMAIN_ID} is taken")
