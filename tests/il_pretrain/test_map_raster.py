"""The map token's data path: rasters recorded by collect, moved by the augmentation as the
tokens are, demanded by BC for a map-token model, rendered by the driver when it drives."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.observation import map_raster, raster_lanes
from plantrl.il_pretrain.bc import BCConfig, train_bc, warp_map
from plantrl.il_pretrain.collect import collect, dataset_info, load_shards, read_index
from plantrl.policies import checkpoint

MAP_MODEL = {"map_token": True, "map_width": 8}


@pytest.fixture(scope="module")
def map_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("map_data")
    collect("short", "train", out, workers=1, limit=2, map_raster=True)
    return out


def _world(scenario: str, seed: int, steps: int):
    from plantrl.policies.expert import Expert

    env = PlanTDrivingEnv({"scenario": scenario})
    env.reset(seed=seed)
    expert = Expert()
    for _ in range(steps):
        env.step(expert.plan(env.world).to_action())
    return env.world


@pytest.mark.parametrize("scenario", ["signalized_junction", "invading_turn"])
def test_the_lane_prefilter_leaves_the_raster_as_it_is(scenario: str) -> None:
    world = _world(scenario, 1, 40)
    kept = raster_lanes(world)
    assert 0 < kept.size <= world.lanes.n
    assert np.array_equal(map_raster(world), map_raster(world, np.arange(world.lanes.n)))
    assert np.array_equal(map_raster(world, np.array([], np.int64)), np.zeros((128, 128), np.uint8))


def test_warp_map_shifts_by_whole_pixels_and_turns_by_quarter_turns() -> None:
    raster = torch.randint(0, 4, (2, 128, 128), generator=torch.Generator().manual_seed(0), dtype=torch.uint8)
    zero = torch.zeros(2)
    assert torch.equal(warp_map(raster, zero, zero), raster)
    # the frame moves 0.5 m (one pixel) to the left: the scene moves one column to the right
    left = warp_map(raster, torch.full((2,), 0.5), zero)
    assert torch.equal(left[:, :, 1:], raster[:, :, :-1]) and not left[:, :, 0].any()
    # the frame turns 90 degrees to the left: what was ahead (top) is now on the right
    turned = warp_map(raster, zero, torch.full((2,), math.pi / 2))
    assert torch.equal(turned, torch.rot90(raster, k=-1, dims=(1, 2)))


def test_warp_map_matches_a_raster_rendered_at_the_moved_pose() -> None:
    """The augmentation's frame move (shift left ``dy``, turn ``phi``) applied to the raster
    agrees with rendering the raster with the ego actually there: the same convention as the
    tokens'. Nearest-pixel resampling differs only along class edges."""
    world = _world("invading_turn", 2, 60)
    e = world.ego
    dy, phi = 0.8, math.radians(4.0)
    before = torch.from_numpy(map_raster(world))[None]
    heading = float(world.actors.heading[e])
    world.actors.position[e] += dy * np.array([-math.sin(heading), math.cos(heading)])
    world.actors.heading[e] = heading + phi
    rendered = map_raster(world)
    inner = (slice(8, 120), slice(8, 120))  # the rim holds what came from beyond the old raster

    def agreement(shift: float, turn: float, road_only: bool = False) -> float:
        warped = warp_map(before, torch.tensor([shift]), torch.tensor([turn]))[0].numpy()[inner]
        mine = rendered[inner]
        return float(((warped > 0) == (mine > 0)).mean() if road_only else (warped == mine).mean())

    assert agreement(dy, phi, road_only=True) > 0.985  # lines are one pixel wide: edges differ more
    assert agreement(dy, phi) > 0.96
    for wrong in ((-dy, phi), (dy, -phi), (0.0, 0.0)):  # the other sign conventions, and no move
        assert agreement(*wrong) < agreement(dy, phi) - 0.03, wrong


def test_collect_records_rasters_and_keeps_one_setting_per_folder(map_dataset: Path, tmp_path: Path) -> None:
    data = load_shards(map_dataset)
    n = data["step"].shape[0]
    assert n > 0 and data["map"].shape == (n, 128, 128) and data["map"].dtype == np.uint8
    assert set(np.unique(data["map"])) <= {0, 1, 2, 3} and (data["map"] == 1).any()
    assert all(r["map_raster"] for r in read_index(map_dataset)["routes"].values())
    with pytest.raises(ValueError, match="with map rasters"):
        collect("short", "train", map_dataset, workers=1, limit=3)
    plain = tmp_path / "plain"
    collect("short", "train", plain, workers=1, limit=1)
    assert "map" not in load_shards(plain)
    assert "map rasters: yes" in dataset_info(map_dataset) and "map rasters: no" in dataset_info(plain)
    with pytest.raises(ValueError, match="--map-raster"):
        load_shards([map_dataset, plain])


@pytest.mark.slow
def test_bc_wants_rasters_for_a_map_model_and_the_driver_draws_them(
    map_dataset: Path, tmp_path: Path
) -> None:
    from plantrl.eval.closed_loop import run_route
    from plantrl.rl_finetune.finetune import finetune
    from plantrl.rl_finetune.finetune_config import FinetuneConfig

    plain = tmp_path / "plain"
    collect("short", "train", plain, workers=1, limit=1)
    cfg = BCConfig(model_preset="tiny", steps=2, batch_size=16)
    with pytest.raises(ValueError, match="collect it with plantrl collect --map-raster"):
        train_bc(plain, tmp_path / "no_maps", cfg, model_overrides=MAP_MODEL)
    run = tmp_path / "map_run"
    val = train_bc(map_dataset, run, cfg, model_overrides=MAP_MODEL)
    assert math.isfinite(val["loss"])
    model, _ = checkpoint.load(run / "model.pt")
    assert model.cfg.map_token and model.map_encoder is not None
    result = run_route(f"bc:{run}", "accident", 0)  # drives: the raster is rendered for it
    assert result["driven_m"] > 0
    with pytest.raises(ValueError, match="map token"):
        finetune(run, tmp_path / "ppo", FinetuneConfig(total_decisions=32), progress_bar=False)
