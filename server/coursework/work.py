"""`CourseWork`: the app's map renders and course lookups, made from the settings and closed
with the app (see `renders` and `lookups` for what each bounds and why)."""

from __future__ import annotations

from dataclasses import dataclass

from server.coursework.lookups import CourseLookups
from server.coursework.renders import MapRenders
from server.settings import CourseSettings


@dataclass(slots=True)
class CourseWork:
    maps: MapRenders
    lookups: CourseLookups

    @classmethod
    def from_settings(cls, settings: CourseSettings) -> CourseWork:
        return cls(
            MapRenders(settings.render_timeout_s, settings.render_idle_s),
            CourseLookups(settings.lookup_timeout_s),
        )

    async def close(self) -> None:
        await self.maps.close()
        self.lookups.close()
