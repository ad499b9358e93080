"""The course an episode ran on, placed for its seed, for the `/scene` topic."""

from __future__ import annotations

import logging
from typing import Any

from server.settings import Settings

log = logging.getLogger(__name__)


def placed_course(
    course: str | None, seed: int | None, settings: Settings | None = None
) -> dict[str, Any] | None:
    """The sim course `course` as placed for `seed` (what `GET /api/courses/{name}?seed=`
    returns), or None: no course (a real robot's location), or one this service cannot read."""
    if course is None:
        return None
    from server.backends.sim import sim_course_map
    from server.errors import ServiceError

    try:
        return sim_course_map(course, seed, settings)
    except (ServiceError, OSError, ValueError) as exc:
        log.info("no scene for course %r: %s", course, exc)
        return None
