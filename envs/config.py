"""The env's typed configuration, and the one boundary where plain dicts become it.

``EnvConfig.from_dict`` rejects unknown keys and wrong types with one ``ConfigError`` that
names the field path (``plantrl/settings.py``), unlike highway-env's ``configure`` (a
shallow update that accepts typos silently).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from plantrl.envs.catalog import SCENES
from plantrl.envs.observation import ObservationConfig
from plantrl.envs.world import WorldConfig
from plantrl.settings import ConfigError, build


@dataclass(frozen=True)
class EnvConfig:
    scene: str = "two_way"  # a key of plantrl.envs.catalog.SCENES
    scene_kwargs: dict[str, Any] = field(default_factory=dict)
    scenario: str | None = None  # a scenario file or packaged family name; replaces ``scene``
    duration_s: float | None = None  # overrides the scene's own duration
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    render_size: tuple[int, int] = (640, 400)  # pixels (width, height)
    render_view_m: float = 80.0  # metres across the rendered view

    def __post_init__(self) -> None:
        if self.scene not in SCENES:
            raise ConfigError(f"EnvConfig.scene: unknown scene {self.scene!r}; known: {sorted(SCENES)}")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ConfigError(f"EnvConfig.duration_s must be > 0, got {self.duration_s!r}")
        if self.render_view_m <= 0:
            raise ConfigError(f"EnvConfig.render_view_m must be > 0, got {self.render_view_m!r}")

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> EnvConfig:
        return build(cls, d or {}, "EnvConfig")
