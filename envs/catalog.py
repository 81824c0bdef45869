"""The named scenes: what ``EnvConfig.scene``, the CLI's ``--scene`` and the registered env
ids refer to."""

from __future__ import annotations

from collections.abc import Callable

from plantrl.envs.junction import scene_junction
from plantrl.envs.scenes import Scene, scene_highway_v0, scene_multi_lane, scene_two_way

SCENES: dict[str, Callable[..., Scene]] = {
    "two_way": scene_two_way,
    "multi_lane": scene_multi_lane,
    "junction": scene_junction,
    "highway_v0": scene_highway_v0,
}
