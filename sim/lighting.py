"""Lighting presets: the paper's three test conditions (§IV-C) as data.

Each preset is a sun (a directional light at an azimuth and elevation, with a colour), the
diffuse light of the sky (MuJoCo's headlight ambient, which lights every surface equally), and
the sky's colours behind the scene. Mean image brightness orders midday > overcast > sunset.

- midday: sun 65 degrees high, white; a blue sky adds a little ambient.
- overcast: no direct sun to speak of; a bright, flat, grey sky does the lighting.
- sunset: sun 6 degrees above the horizon, orange; the sky is dim and warm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ballbot.scenario import Lighting

RGB = tuple[float, float, float]


@dataclass(frozen=True, slots=True, kw_only=True)
class LightingPreset:
    """One lighting condition.

    Attributes:
        name: which of the paper's conditions this is.
        sun_azimuth_rad: direction the sunlight comes from, in the court frame (0 = from +x).
        sun_elevation_rad: the sun's height above the horizon.
        sun_rgb: diffuse colour and intensity of direct sunlight.
        sun_specular_rgb: its specular part.
        sky_ambient_rgb: light from the sky, equal on every surface.
        sky_zenith_rgb: the sky's colour overhead (skybox).
        sky_horizon_rgb: the sky's colour at the horizon (skybox).
    """

    name: Lighting
    sun_azimuth_rad: float
    sun_elevation_rad: float
    sun_rgb: RGB
    sun_specular_rgb: RGB
    sky_ambient_rgb: RGB
    sky_zenith_rgb: RGB
    sky_horizon_rgb: RGB

    def sun_direction(self) -> tuple[float, float, float]:
        """Unit vector the sunlight travels along (from the sun towards the ground)."""
        c = math.cos(self.sun_elevation_rad)
        return (
            -c * math.cos(self.sun_azimuth_rad),
            -c * math.sin(self.sun_azimuth_rad),
            -math.sin(self.sun_elevation_rad),
        )


PRESETS: dict[Lighting, LightingPreset] = {
    preset.name: preset
    for preset in (
        LightingPreset(
            name=Lighting.MIDDAY,
            sun_azimuth_rad=math.radians(200.0),
            sun_elevation_rad=math.radians(65.0),
            sun_rgb=(0.75, 0.74, 0.70),
            sun_specular_rgb=(0.15, 0.15, 0.15),
            sky_ambient_rgb=(0.38, 0.40, 0.43),
            sky_zenith_rgb=(0.35, 0.55, 0.85),
            sky_horizon_rgb=(0.75, 0.85, 0.95),
        ),
        LightingPreset(
            name=Lighting.OVERCAST,
            sun_azimuth_rad=math.radians(150.0),
            sun_elevation_rad=math.radians(50.0),
            sun_rgb=(0.16, 0.16, 0.17),
            sun_specular_rgb=(0.02, 0.02, 0.02),
            sky_ambient_rgb=(0.62, 0.63, 0.65),
            sky_zenith_rgb=(0.62, 0.63, 0.66),
            sky_horizon_rgb=(0.78, 0.78, 0.80),
        ),
        LightingPreset(
            name=Lighting.SUNSET,
            sun_azimuth_rad=math.radians(260.0),
            sun_elevation_rad=math.radians(6.0),
            sun_rgb=(0.95, 0.55, 0.30),
            sun_specular_rgb=(0.10, 0.06, 0.03),
            sky_ambient_rgb=(0.36, 0.30, 0.30),
            sky_zenith_rgb=(0.22, 0.25, 0.45),
            sky_horizon_rgb=(0.95, 0.60, 0.35),
        ),
    )
}


def lighting_preset(lighting: Lighting) -> LightingPreset:
    """Return the preset for ``lighting``."""
    return PRESETS[lighting]
