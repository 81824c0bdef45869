"""Argument helpers that several sub-command groups share."""

from __future__ import annotations

import argparse

from plantrl.envs.observation import OBJECT_RANGES
from plantrl.parallel import BACKENDS
from plantrl.policies.plant import GENERATORS, MODEL_PRESETS, PATH_BASES, REPRESENTATIONS


def int_list(flag: str, text: str) -> tuple[int, ...]:
    """``"10,11,12"`` as integers; one clear error naming the flag otherwise."""
    try:
        return tuple(int(x) for x in text.split(",")) if text else ()
    except ValueError:
        raise SystemExit(f"{flag}: expected integers separated by commas, got {text!r}") from None


def add_backend(p: argparse.ArgumentParser, what: str = "where routes run") -> None:
    p.add_argument(
        "--backend",
        default=None,
        choices=BACKENDS,
        help=f"{what}: local worker processes, or Ray tasks on the cluster RAY_ADDRESS "
        "names or a local Ray instance (default: ray if RAY_ADDRESS is set, else local)",
    )


def add_device(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--device",
        default="cpu",
        choices=("auto", "cpu", "cuda"),
        help="where torch trains: auto takes the GPU when torch sees one (default cpu)",
    )


def add_model_preset(p: argparse.ArgumentParser, default: str = "cpu") -> None:
    # --preset: the spelling before the pipeline's presets took that name; kept as an alias
    p.add_argument(
        "--model-preset",
        "--preset",
        dest="model_preset",
        default=default,
        choices=sorted(MODEL_PRESETS),
        help=f"the PlanT size (default {default})",
    )


def add_model_flags(p: argparse.ArgumentParser) -> None:
    """The flags that change the model away from its preset (``model_overrides``)."""
    p.add_argument(
        "--representation", default="", choices=("", *REPRESENTATIONS), help="default: the preset's"
    )
    p.add_argument("--generator", default="", choices=("", *GENERATORS), help="default: the preset's")
    p.add_argument(
        "--path-base",
        default="",
        choices=("", *PATH_BASES),
        help="what the path head adds to (default: the preset's)",
    )
    p.add_argument(
        "--object-range",
        default="",
        choices=("", *OBJECT_RANGES),
        help="objects the model sees: PlanT 2.0's ellipse or the original 30 m circle (default: ellipse)",
    )
    p.add_argument(
        "--map-token",
        action="store_true",
        help="add the map token (a ResNet-18-style raster encoder); the data needs collect --map-raster",
    )
    p.add_argument(
        "--map-width",
        type=int,
        default=0,
        help="the map encoder's first-stage channels (default: the preset's)",
    )
    p.add_argument(
        "--dropout",
        type=float,
        default=None,
        help="in the transformer blocks, while training BC (default: the preset's; PPO runs without)",
    )


def model_overrides(args: argparse.Namespace) -> dict[str, object]:
    """The model flags given on the command line; the rest come from the preset."""
    names = ("representation", "generator", "path_base", "object_range", "map_width")
    out: dict[str, object] = {k: getattr(args, k) for k in names if getattr(args, k, "")}
    if getattr(args, "map_token", False):
        out["map_token"] = True
    if getattr(args, "dropout", None) is not None:  # 0 is a value here, not "not given"
        out["dropout"] = args.dropout
    return out
