"""The env's typed configuration, and the one boundary where plain dicts become it.

``EnvConfig.from_dict`` rejects unknown keys and wrong types with one ``ConfigError`` that
names the field path, unlike highway-env's ``configure`` (a shallow update that accepts
typos silently).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from typing import Any

from plantrl.envs.controllers import EgoModelConfig
from plantrl.envs.events import EventConfig
from plantrl.envs.observation import ObservationConfig
from plantrl.envs.world import WorldConfig


class ConfigError(ValueError):
    """A configuration value is unknown, of the wrong type or out of range."""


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
        from plantrl.envs.catalog import SCENES

        if self.scene not in SCENES:
            raise ConfigError(f"EnvConfig.scene: unknown scene {self.scene!r}; known: {sorted(SCENES)}")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ConfigError(f"EnvConfig.duration_s must be > 0, got {self.duration_s!r}")
        if self.render_view_m <= 0:
            raise ConfigError(f"EnvConfig.render_view_m must be > 0, got {self.render_view_m!r}")

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> EnvConfig:
        return _build(cls, d or {}, "EnvConfig")


_NESTED = {ObservationConfig, WorldConfig, EgoModelConfig, EventConfig}


def _build(cls: type, d: Any, path: str) -> Any:
    if not isinstance(d, dict):
        raise ConfigError(f"{path}: expected a mapping, got {type(d).__name__}")
    known = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - set(known))
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {unknown}; known: {sorted(known)}")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in d.items():
        kwargs[name] = _coerce(hints[name], value, f"{path}.{name}")
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        # "WorldConfig.despawn_s must be ..." -> "EnvConfig.world.despawn_s: must be ..."
        message = str(exc)
        prefix = f"{cls.__name__}."
        if message.startswith(prefix):
            name, _, rest = message[len(prefix) :].partition(" ")
            raise ConfigError(f"{path}.{name}: {rest}") from None
        raise ConfigError(f"{path}: {message}") from None


def _coerce(hint: Any, value: Any, path: str) -> Any:
    if hint in _NESTED:
        if isinstance(value, hint):
            return value
        return _build(hint, value, path)
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (types.UnionType, typing.Union):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(inner[0], value, path)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{path}: expected a number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{path}: expected an integer, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple) or len(value) != len(args):
            raise ConfigError(f"{path}: expected {len(args)} values, got {value!r}")
        return tuple(_coerce(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: expected a mapping, got {type(value).__name__}")
        return dict(value)
    return value
