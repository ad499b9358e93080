"""The sun of a course: where it shines from and how bright, drawn per trial.

A course's `[light]` sets the nominal sun (`azimuth_deg`: the compass direction the light
travels in, 0 = along +x; `elevation_deg` above the horizon; `intensity`, 1 = the default);
its `[random]` takes `light_azimuth_deg`, `light_elevation_deg` and `light_intensity` as ± ranges
drawn per trial, so shadows move and the floor's colour changes between trials — what a model
of the floor by its colour has to live with. The defaults are the light every course had before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

AZIMUTH_DEG = 36.87  # the sun every course had: travelling along (0.4, 0.3, -1)
ELEVATION_DEG = (10.0, 90.0)
INTENSITY = (0.2, 2.0)
SUN_RGB = (0.75, 0.75, 0.72)  # the sun's colour at intensity 1
AMBIENT, HEADLIGHT = 0.35, 0.25  # the even light at intensity 1 (the sky's share)


class LightSpec(BaseModel):
    """The nominal sun of a course (`[light]`)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    azimuth_deg: Annotated[float, Field(ge=-360.0, le=360.0)] = round(
        math.degrees(math.atan2(0.3, 0.4)), 3
    )
    elevation_deg: Annotated[float, Field(ge=ELEVATION_DEG[0], le=ELEVATION_DEG[1])] = round(
        math.degrees(math.atan2(1.0, 0.5)), 3
    )
    intensity: Annotated[float, Field(ge=INTENSITY[0], le=INTENSITY[1])] = 1.0


class LightJitter(BaseModel):
    """The ± ranges of the sun drawn per trial, in a course's `[random]`."""

    light_azimuth_deg: Annotated[float, Field(ge=0.0, le=180.0)] = 0.0
    light_elevation_deg: Annotated[float, Field(ge=0.0, le=80.0)] = 0.0
    light_intensity: Annotated[float, Field(ge=0.0, le=1.8)] = 0.0


@dataclass(frozen=True, slots=True)
class Light:
    """One trial's sun."""

    azimuth_deg: float
    elevation_deg: float
    intensity: float

    @property
    def direction(self) -> list[float]:
        """The unit vector the light travels along (downwards)."""
        az, el = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        return [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el)]

    def to_dict(self) -> dict[str, float]:
        return {
            "azimuth_deg": self.azimuth_deg,
            "elevation_deg": self.elevation_deg,
            "intensity": self.intensity,
        }


def draw_light(spec: LightSpec, jitter: LightJitter, rng: np.random.Generator | None) -> Light:
    """The trial's sun: the nominal one moved by the ranges (none for `rng=None`), kept in
    the sun's limits."""

    def draw(half: float) -> float:
        return 0.0 if rng is None or half == 0 else float(rng.uniform(-half, half))

    elevation = spec.elevation_deg + draw(jitter.light_elevation_deg)
    intensity = spec.intensity + draw(jitter.light_intensity)
    return Light(
        azimuth_deg=spec.azimuth_deg + draw(jitter.light_azimuth_deg),
        elevation_deg=min(max(elevation, ELEVATION_DEG[0]), ELEVATION_DEG[1]),
        intensity=min(max(intensity, INTENSITY[0]), INTENSITY[1]),
    )


def add_sun(spec: mujoco.MjSpec, light: Light) -> None:
    """The sun (casting shadows) and the even light of the sky, scaled by the intensity."""
    sun = spec.worldbody.add_light(name="sun", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    sun.dir = light.direction
    sun.pos = [0, 0, 6]
    sun.diffuse = [c * light.intensity for c in SUN_RGB]
    sun.specular = [0.1, 0.1, 0.1]
    sun.castshadow = True
    even = min(1.0, light.intensity)  # the sky's light, which only dims (brighter saturates)
    spec.visual.headlight.ambient = [AMBIENT * even] * 3
    spec.visual.headlight.diffuse = [HEADLIGHT * even] * 3
