"""Plain data to typed configs: the one place where dicts (a JSON or YAML file, an env's
``config=``) and ``KEY=VALUE`` overrides from the command line become frozen dataclasses.

``build(cls, data, path)`` rejects unknown keys and wrong types with one ``ConfigError``
naming the field path (``EnvConfig.world.despawn_s: ...``), unlike a plain ``cls(**data)``
or highway-env's ``configure`` (a shallow update that accepts typos silently). Nested
dataclass fields take nested mappings. ``parse_assignments`` turns ``["a.b=1", "c=x"]``
into ``{"a": {"b": 1}, "c": "x"}``; ``override`` applies such assignments to a config.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value is unknown, of the wrong type or out of range."""


def build(cls: type[T], data: Any, path: str | None = None) -> T:
    """``cls`` from a mapping of its fields (missing fields keep their defaults)."""
    path = path or cls.__name__
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: expected a mapping, got {type(data).__name__}")
    known = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {unknown}; known: {sorted(known)}")
    hints = typing.get_type_hints(cls)
    kwargs = {name: _coerce(hints[name], value, f"{path}.{name}") for name, value in data.items()}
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
            raise ConfigError(f"{path}.{name.rstrip(':')}: {rest}") from None
        raise ConfigError(f"{path}: {message}") from None


def parse_assignments(items: Iterable[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings as a nested mapping; dots in KEY nest. VALUE is read as JSON
    (numbers, true/false, null, lists) and else kept as a plain string (``sampler=plan``)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key or not text:
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        try:
            value: Any = json.loads(text)
        except json.JSONDecodeError:
            value = text
        *parents, leaf = key.split(".")
        node = out
        for name in parents:
            child = node.setdefault(name, {})
            if not isinstance(child, dict):
                raise ConfigError(f"--set {item!r}: {name} was given a value already")
            node = child
        node[leaf] = value
    return out


def merge(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``changes`` laid over it, mappings merged key by key."""
    out = dict(base)
    for key, value in changes.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def override(cfg: T, items: Iterable[str]) -> T:
    """``cfg`` with ``KEY=VALUE`` assignments applied, checked as ``build`` checks."""
    return build(type(cfg), merge(dataclasses.asdict(cfg), parse_assignments(items)))  # type: ignore[call-overload]


def _coerce(hint: Any, value: Any, path: str) -> Any:
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return value if isinstance(value, hint) else build(hint, value, path)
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
        if len(args) == 2 and args[1] is Ellipsis:  # tuple[int, ...]
            items = value if isinstance(value, list | tuple) else [value]
            return tuple(_coerce(args[0], v, f"{path}[{i}]") for i, v in enumerate(items))
        if not isinstance(value, list | tuple) or len(value) != len(args):
            raise ConfigError(f"{path}: expected {len(args)} values, got {value!r}")
        return tuple(_coerce(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{path}: expected a mapping, got {type(value).__name__}")
        if len(args) == 2:
            return {k: _coerce(args[1], v, f"{path}[{k!r}]") for k, v in value.items()}
        return dict(value)
    return value
