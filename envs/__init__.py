"""The driving world on highway-env, its gymnasium env, observation tokens and rendering.

Importing this package registers the env ids ``plantrl/<Scene>-v0``.
"""

from gymnasium.envs.registration import register, registry

ENV_IDS = {
    "plantrl/TwoWayRoad-v0": {"scene": "two_way"},
    "plantrl/TwoWayRoadCurved-v0": {"scene": "two_way", "scene_kwargs": {"curved": True}},
    "plantrl/TwoWayRoad2x2-v0": {"scene": "two_way", "scene_kwargs": {"lanes_per_direction": 2}},
    "plantrl/MultiLane-v0": {"scene": "multi_lane"},
    "plantrl/JunctionLights-v0": {"scene": "junction", "scene_kwargs": {"control": "lights"}},
    "plantrl/JunctionStop-v0": {"scene": "junction", "scene_kwargs": {"control": "stop"}},
}

for _env_id, _config in ENV_IDS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point="plantrl.envs.env:PlanTDrivingEnv", kwargs={"config": _config})
