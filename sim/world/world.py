"""The simulated world: ground, herds and the renderer, advanced in time."""

from __future__ import annotations

from functools import lru_cache
from typing import Literal

import numpy as np

from perception.camera import CameraConfig
from sim.scenario import GroundConfig, HerdConfig, OriginConfig, Scenario
from sim.world.appearance import default_library
from sim.world.geometry import CameraPose, GeodeticFrame, PinholeView
from sim.world.ground import GroundTexture, sun_shadow_vector
from sim.world.herds import AnimalState, HerdSimulation
from sim.world.renderer import RenderedFrame, SceneRenderer
from sim.world.species import SPECIES
from sim.world.sprites import Sprite, make_sprite


class World:
    """Flat savanna ground with herds on it, anchored at a geodetic origin.

    ``seed`` fixes the ground texture, every animal's coat and the whole herd
    motion, so the same seed and the same sequence of ``step`` calls give the
    same frames. ``appearance="real"`` draws zebras and giraffes seen
    obliquely as standing cut-outs of real animals (built from ``../shared``
    on first need; sprites where it is absent), ``"sprites"`` draws every
    animal as a top-down sprite.
    """

    def __init__(
        self,
        herds: list[HerdConfig],
        seed: int = 0,
        origin: OriginConfig | None = None,
        ground: GroundConfig | None = None,
        appearance: Literal["real", "sprites"] = "real",
    ):
        if appearance not in ("real", "sprites"):
            raise ValueError(f"appearance must be 'real' or 'sprites', got {appearance!r}")
        origin = origin or OriginConfig()
        ground = ground or GroundConfig()
        self.frame = GeodeticFrame(origin.lat_deg, origin.lon_deg, origin.ground_alt_amsl_m)
        self.time_s = 0.0
        self._herds = HerdSimulation(herds, np.random.default_rng([seed, 0x4E8D]))
        coat_rng = np.random.default_rng([seed, 0xC0A7])
        self._sprites: dict[int, Sprite] = {
            i + 1: make_sprite(species, coat_rng) for i, species in enumerate(self._herds.species)
        }
        self._shadow_heights = {i + 1: SPECIES[s].shadow_height_m for i, s in enumerate(self._herds.species)}
        self._ground_config, self._seed, self._appearance = ground, seed, appearance
        self._renderer: SceneRenderer | None = None  # built on the first render: motion-only users skip it
        self._cycles: dict[int, str] = {}  # the appearance cycle each animal was last drawn with

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, seed: int | None = None, appearance: Literal["real", "sprites"] = "real"
    ) -> "World":
        """The world of ``scenario``; ``seed`` overrides the scenario's seed."""
        return cls(
            scenario.herds, scenario.seed if seed is None else seed, scenario.origin, scenario.ground, appearance
        )

    def step(self, dt_s: float) -> None:
        """Advance the animals by ``dt_s`` seconds."""
        self._herds.step(dt_s)
        self.time_s += dt_s

    @property
    def animals(self) -> tuple[AnimalState, ...]:
        """Every animal now, ids 1..N in scenario order, with geodetic positions."""
        sim = self._herds
        heights = np.array([SPECIES[s].back_height_m for s in sim.species])
        lat, lon, alt = self.frame.to_geodetic(sim.positions[:, 0], sim.positions[:, 1], heights)
        behaviours = sim.behaviour_names()
        return tuple(
            AnimalState(
                animal_id=i + 1,
                species=species,
                coco_class=SPECIES[species].coco_class,
                east_m=float(sim.positions[i, 0]),
                north_m=float(sim.positions[i, 1]),
                up_m=float(heights[i]),
                heading_deg=float(sim.headings_deg[i]),
                behaviour=behaviours[i],
                speed_m_s=float(sim.speeds[i]),
                lat_deg=float(lat[i]),
                lon_deg=float(lon[i]),
                alt_amsl_m=float(alt[i]),
                distance_m=float(sim.walked_m[i]),
            )
            for i, species in enumerate(sim.species)
        )

    def render(self, pose: CameraPose, camera: CameraConfig) -> RenderedFrame:
        """The image, instance id map and ground-truth boxes seen from ``pose``."""
        if self._renderer is None:
            texture = _ground_texture(self._ground_config, self._seed)
            library = default_library if self._appearance == "real" else None
            self._renderer = SceneRenderer(texture, sun_shadow_vector(self._ground_config), library)
        frame = self._renderer.render(
            PinholeView(pose, camera), list(self.animals), self._sprites, self._shadow_heights, self._cycles
        )
        self._cycles.update({i: drawn.cycle for i, drawn in frame.appearance.items() if drawn.cycle is not None})
        return frame


@lru_cache(maxsize=2)
def _ground_texture(ground: GroundConfig, seed: int) -> GroundTexture:
    """Textures take seconds to synthesise; worlds of the same seed (re-runs, tests) share them."""
    return GroundTexture(ground, seed)
