"""The PlanT 2.0 network: every representation and generator, masking, attention, checkpoints."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from plantrl.policies import checkpoint
from plantrl.policies.plant import (
    GENERATORS,
    REPRESENTATIONS,
    PlanT,
    crash_adjusted,
    model_preset,
    path_from_waypoints,
    route_at_path_stations,
)


def _obs(b: int = 3, n: int = 40, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    cls = torch.randint(0, 7, (b, n), generator=g)
    cls[:, n // 2 :] = 0  # padding in the second half
    return {
        "objects": torch.randn(b, n, 6, generator=g) * 10,
        "object_class": cls,
        "route": torch.randn(b, 20, 2, generator=g),
        "speed_limit": torch.randint(0, 4, (b, 1), generator=g),
        "map": torch.randint(0, 4, (b, 128, 128), generator=g),
    }


@pytest.mark.parametrize("representation", REPRESENTATIONS)
@pytest.mark.parametrize("generator", GENERATORS)
def test_every_head_gives_a_path_and_waypoints(representation: str, generator: str) -> None:
    model = PlanT(model_preset("tiny", representation=representation, generator=generator))
    out = model(_obs())
    assert out["path"].shape == (3, 20, 2) and out["waypoints"].shape == (3, 8, 2)
    assert torch.isfinite(out["path"]).all() and torch.isfinite(out["waypoints"]).all()
    assert ("speed_logits" in out) == (representation == "PATH")
    assert out["forecast_x"].shape == (3, 40, 192)


def test_padding_is_masked_and_attention_is_returned() -> None:
    model = PlanT(model_preset("tiny", map_token=True, map_width=8)).eval()
    obs = _obs()
    garbage = dict(obs)
    objects = obs["objects"].clone()
    objects[:, 20:] = 1e3 * torch.randn_like(objects[:, 20:])  # padded slots: any values
    garbage["objects"] = objects
    with torch.no_grad():
        a, b = model(obs, need_attention=True), model(garbage)
    assert torch.allclose(a["path"], b["path"], atol=1e-5)
    att = a["object_attention"]
    assert att.shape == (3, 40) and torch.all(att[:, 20:] == 0) and torch.all(att.sum(-1) > 0)


def test_ego_speed_is_not_an_input() -> None:
    model = PlanT(model_preset("tiny"))
    assert "ego_speed" not in str(model.embed.__code__.co_names)
    obs = _obs()
    obs["ego_speed"] = torch.full((3, 1), 30.0)
    with torch.no_grad():
        assert torch.allclose(model.eval()(obs)["path"], model(_obs())["path"])


def test_path_from_waypoints_spacing() -> None:
    wps = torch.stack([torch.arange(1, 9, dtype=torch.float32) * 2.5, torch.zeros(8)], -1)[None]
    path = path_from_waypoints(wps)
    assert torch.allclose(path[0, :, 0], torch.arange(20, dtype=torch.float32), atol=1e-5)


def test_checkpoint_round_trip_and_clear_errors(tmp_path: Path) -> None:
    model = PlanT(model_preset("tiny")).eval()
    f = checkpoint.save(tmp_path / "m.pt", model, {"epoch": 3})
    loaded, meta = checkpoint.load(f, expect=model_preset("tiny"))
    assert meta == {"epoch": 3}
    obs = _obs()
    with torch.no_grad():
        assert torch.equal(model(obs)["path"], loaded.eval()(obs)["path"])
    with pytest.raises(checkpoint.CheckpointError, match="another model config.*hidden"):
        checkpoint.load(f, expect=model_preset("quick"))
    bad = tmp_path / "cut.pt"
    bad.write_bytes(f.read_bytes()[:500])
    with pytest.raises(checkpoint.CheckpointError, match="not a readable PlanT checkpoint"):
        checkpoint.load(bad)
    with pytest.raises(checkpoint.CheckpointError, match="no such checkpoint"):
        checkpoint.load(tmp_path / "none.pt")
    with pytest.raises(ValueError, match="representation"):
        model_preset("tiny", representation="SPLINE")


def test_average_of_checkpoints_is_the_mean_of_their_weights(tmp_path: Path) -> None:
    torch.manual_seed(0)
    a, b = PlanT(model_preset("tiny")), PlanT(model_preset("tiny"))  # two different initialisations
    fa, fb = checkpoint.save(tmp_path / "a.pt", a), checkpoint.save(tmp_path / "b.pt", b)
    soup = checkpoint.average([fa, fb]).state_dict()
    sa, sb = a.state_dict(), b.state_dict()
    assert any(not torch.equal(sa[k], sb[k]) for k in sa)
    for key in sa:
        assert torch.allclose(soup[key], (sa[key] + sb[key]) / 2), key
    other = checkpoint.save(tmp_path / "c.pt", PlanT(model_preset("tiny", crash_response=True)))
    with pytest.raises(checkpoint.CheckpointError, match="another model config.*crash_response"):
        checkpoint.average([fa, other])


def _arc(s: torch.Tensor, radius: float = 45.0) -> torch.Tensor:
    """Points at arc lengths ``s`` of a right-hand bend starting at the ego."""
    a = s / radius
    return torch.stack([radius * torch.sin(a), -radius * (1 - torch.cos(a))], -1)


def test_route_at_path_stations_reads_the_route_1_m_apart_from_the_ego() -> None:
    route = _arc(2.5 + torch.arange(20, dtype=torch.float32))[None]  # the observation's layout
    stations = route_at_path_stations(route)[0]
    exact = _arc(torch.arange(20, dtype=torch.float32))
    assert torch.allclose(stations[3:], exact[3:], atol=0.01)  # between route points
    assert torch.allclose(stations[:3], exact[:3], atol=0.01)  # extrapolated behind the first


@pytest.mark.parametrize("base", ["route", "route_shape"])
def test_the_path_head_adds_to_its_base(base: str) -> None:
    torch.manual_seed(0)
    obs = _obs()
    on, off = PlanT(model_preset("tiny", path_base=base)).eval(), PlanT(model_preset("tiny")).eval()
    off.load_state_dict(on.state_dict())
    assert off.cfg.path_base == "none"
    stations = route_at_path_stations(obs["route"])
    expected = stations if base == "route" else stations - stations[:, :1]
    with torch.no_grad():
        assert torch.allclose(on(obs)["path"] - off(obs)["path"], expected, atol=1e-5)
        # a head that says nothing: "route" goes back to the route, "route_shape" keeps the
        # ego's offset from it
        assert on.path_head is not None
        on.path_head.out.weight.zero_()
        on.path_head.out.bias.zero_()
        shifted = dict(obs, route=obs["route"] + torch.tensor([0.0, 1.5]))
        gap = on(shifted)["path"] - on(obs)["path"]
        assert torch.allclose(
            gap[..., 1], torch.full_like(gap[..., 1], 1.5 if base == "route" else 0.0), atol=1e-5
        )
    with pytest.raises(ValueError, match="path_base"):
        model_preset("tiny", path_base="lane")


def test_circle30_masks_the_objects_beyond_30_m_in_plans_and_forecast_loss() -> None:
    from plantrl.il_pretrain.bc import BCConfig, bc_losses

    torch.manual_seed(0)
    obs = _obs(b=1, n=4)
    obs["object_class"] = torch.tensor([[1, 1, 0, 0]])  # two vehicles, then padding
    obs["objects"][0, 0, :2] = torch.tensor([20.0, 0.0])
    obs["objects"][0, 1, :2] = torch.tensor([45.0, 0.0])  # inside the ellipse, outside 30 m
    near, far = (
        PlanT(model_preset("tiny", object_range="circle30")).eval(),
        PlanT(model_preset("tiny")).eval(),
    )
    far.load_state_dict(near.state_dict())

    def moved(i: int) -> dict[str, torch.Tensor]:
        objects = obs["objects"].clone()
        objects[0, i, 3] += 5.0  # a different speed
        return dict(obs, objects=objects)

    with torch.no_grad():
        assert torch.equal(near(moved(1))["waypoints"], near(obs)["waypoints"])
        assert not torch.allclose(near(moved(0))["waypoints"], near(obs)["waypoints"])
        assert not torch.allclose(far(moved(1))["waypoints"], far(obs)["waypoints"])
    labels = {
        "waypoints": torch.zeros(1, 8, 2),
        "path": torch.zeros(1, 20, 2),
        "target_speed": torch.zeros(1),
        "forecast": torch.zeros(1, 4, 4),
        "forecast_mask": torch.tensor([[1.0, 1.0, 0.0, 0.0]]),
    }
    batch = dict(obs, **labels)
    other = dict(batch, forecast=batch["forecast"].clone())
    other["forecast"][0, 1] = torch.tensor([30.0, 5.0, 1.0, 8.0])  # a label of the unseen object
    with torch.no_grad():
        loss = bc_losses(near, near(batch), batch, BCConfig())["forecast_ce"]
        assert torch.equal(loss, bc_losses(near, near(other), other, BCConfig())["forecast_ce"])
        assert not torch.equal(
            bc_losses(far, far(batch), batch, BCConfig())["forecast_ce"],
            bc_losses(far, far(other), other, BCConfig())["forecast_ce"],
        )
    with pytest.raises(ValueError, match="object_range"):
        model_preset("tiny", object_range="circle50")


def test_the_crash_response_slows_only_collided_rows_and_starts_as_no_change() -> None:
    torch.manual_seed(0)
    wps = torch.cumsum(torch.rand(4, 8, 2) + torch.tensor([1.0, 0.0]), dim=1)
    collided = torch.tensor([[0.0], [1.0], [1.0], [0.0]])

    def speed(w: torch.Tensor) -> torch.Tensor:
        return (w[:, 3] - w[:, 2]).norm(dim=-1) / 0.25

    assert torch.equal(crash_adjusted(wps, collided, torch.zeros(2)), wps)  # bit for bit
    halved = crash_adjusted(wps, collided, torch.tensor([math.log(0.5), 0.0]))
    assert torch.equal(halved[[0, 3]], wps[[0, 3]])
    assert torch.allclose(speed(halved[[1, 2]]), 0.5 * speed(wps[[1, 2]]), atol=1e-5)
    slower = crash_adjusted(wps, collided, torch.tensor([0.0, -0.5]))
    assert torch.allclose(speed(slower[[1, 2]]), speed(wps[[1, 2]]) - 0.5, atol=1e-5)
    # an offset below minus the (gained) speed plans a stop, not a reversed plan the
    # controller would read as speed
    stop = crash_adjusted(wps, collided, torch.tensor([0.0, -float(speed(wps).max()) - 0.1]))
    assert torch.all(stop[[1, 2]] == 0)
    # the model applies it, and needs the key to do so
    model = PlanT(model_preset("tiny", crash_response=True)).eval()
    obs = _obs(b=2)
    with pytest.raises(KeyError, match="collided"):
        model(obs)
    with torch.no_grad():
        model.crash_speed_map[1] = -1e3  # type: ignore[index]
        out = model({**obs, "collided": torch.tensor([[0.0], [1.0]])})
        plain = PlanT(model_preset("tiny"))
        plain.load_state_dict(model.state_dict(), strict=False)
        ref = plain.eval()(obs)
    assert torch.equal(out["waypoints"][0], ref["waypoints"][0]) and torch.all(out["waypoints"][1] == 0)
    assert torch.equal(out["path"], ref["path"])  # steering is left alone
