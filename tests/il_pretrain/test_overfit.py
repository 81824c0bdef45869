"""Learning works: the tiny model memorises 128 scenes to a waypoint L1 below 5 cm.

Real expert frames cannot pass this: ego speed is not an input, so frames with near-equal
tokens carry labels metres apart (docs/plant.md). These scenes keep the
data's layout and value ranges, but their labels are a function of the tokens alone: follow
the route, a constant-curvature bend, at the speed limit's cruise speed or slower behind a
lead vehicle; cars in the next lanes change nothing but their own forecasts.
"""

from __future__ import annotations

import pytest
import torch

from plantrl.envs.actors import ObjectClass
from plantrl.envs.controllers import N_PATH, N_WAYPOINTS
from plantrl.envs.observation import ROUTE_START, ROUTE_STEP
from plantrl.envs.route import SPEED_LIMITS_KMH
from plantrl.il_pretrain.bc import BCConfig, bc_losses
from plantrl.policies.plant import PlanT, model_preset

WAYPOINT_DT = 0.25  # s between waypoints
HAS_LEAD = 0.9  # the share of scenes with a car ahead on the route
SLOTS = 6  # object slots: a lead vehicle and up to 5 in the next lanes


def _bend(s: torch.Tensor, kappa: torch.Tensor) -> torch.Tensor:
    """Points (..., 2) at arc lengths ``s`` (B, K) of a bend of curvature ``kappa`` (B,)
    that starts at the ego heading along x."""
    k = kappa.unsqueeze(-1)
    straight = k.abs() < 1e-6
    k_safe = torch.where(straight, torch.ones_like(k), k)
    x = torch.where(straight, s, torch.sin(s * k_safe) / k_safe)
    y = torch.where(straight, 0.5 * k * s**2, (1 - torch.cos(s * k_safe)) / k_safe)
    return torch.stack([x, y], dim=-1)


def scenes_whose_tokens_decide_the_labels(n: int, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)

    def uniform(lo: float, hi: float, *shape: int) -> torch.Tensor:
        return lo + (hi - lo) * torch.rand(*shape, generator=g)

    kappa = uniform(-1 / 100, 1 / 100, n)
    limit = torch.randint(0, len(SPEED_LIMITS_KMH), (n,), generator=g)
    cruise = torch.tensor(SPEED_LIMITS_KMH, dtype=torch.float32)[limit] / 3.6 * 0.6
    lead_s = uniform(6.0, 40.0, n)
    has_lead = torch.rand(n, generator=g) < HAS_LEAD
    speed = torch.where(has_lead, torch.minimum(cruise, ((lead_s - 6.0) / 2.0).clamp_min(0.0)), cruise)

    objects = torch.zeros(n, SLOTS, 6)
    cls = torch.zeros(n, SLOTS, dtype=torch.long)
    size = torch.tensor([2.0, 4.8])  # width, length
    objects[:, 0, :2] = _bend(lead_s.unsqueeze(1), kappa)[:, 0]
    objects[:, 0, 2] = lead_s * kappa  # the bend's heading there
    objects[:, 0, 3] = uniform(0.0, 8.0, n)
    objects[:, 0, 4:] = size
    cls[:, 0] = torch.where(has_lead, int(ObjectClass.VEHICLE), 0)
    others = torch.randint(0, SLOTS, (n,), generator=g)
    for j in range(1, SLOTS):
        s = uniform(-30.0, 60.0, n)
        side = torch.where(torch.rand(n, generator=g) < 0.5, -3.5, 3.5)  # the lane left or right
        normal = torch.stack([-torch.sin(s * kappa), torch.cos(s * kappa)], dim=-1)
        objects[:, j, :2] = _bend(s.unsqueeze(1), kappa)[:, 0] + side.unsqueeze(-1) * normal
        objects[:, j, 2] = s * kappa
        objects[:, j, 3] = uniform(0.0, 12.0, n)
        objects[:, j, 4:] = size
        cls[:, j] = torch.where(others >= j, int(ObjectClass.VEHICLE), 0)
    objects[cls == 0] = 0.0
    order = torch.argsort((cls == 0).float(), dim=1, stable=True)  # real tokens first, as in the data
    objects = torch.gather(objects, 1, order.unsqueeze(-1).expand(-1, -1, 6))
    cls = torch.gather(cls, 1, order)

    heading = torch.stack([objects[..., 2].cos(), objects[..., 2].sin()], dim=-1)
    forecast = torch.cat(
        [objects[..., :2] + WAYPOINT_DT * objects[..., 3:4] * heading, objects[..., 2:4]], dim=-1
    )
    stations = torch.arange(N_PATH, dtype=torch.float32).expand(n, -1)
    times = WAYPOINT_DT * torch.arange(1, N_WAYPOINTS + 1, dtype=torch.float32)
    return {
        "objects": objects,
        "object_class": cls,
        "route": _bend(ROUTE_START + ROUTE_STEP * stations, kappa),
        "speed_limit": limit.unsqueeze(1),
        "path": _bend(stations, kappa),
        "waypoints": _bend(speed.unsqueeze(1) * times, kappa),
        "target_speed": speed,
        "forecast": forecast,
        "forecast_mask": (cls > 0).float(),
    }


@pytest.fixture
def one_thread():
    """Training to a threshold depends on the order of float sums, which the thread count
    changes: pin it, and give the rest of the suite its setting back."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.mark.slow
def test_the_tiny_model_memorises_128_scenes_to_5_cm(one_thread: None) -> None:
    torch.manual_seed(0)
    batch = scenes_whose_tokens_decide_the_labels(128)
    model = PlanT(model_preset("tiny"))
    # Full batch, one-cycle lr up to 2e-2 (about 90 s on one core). Measured waypoint L1 over
    # scene seeds 0 and 1, init seeds 0 to 2 and 1 or 2 threads: 0.014 to 0.018 m. With 256
    # scenes the same steps gave 0.021 to 0.049 m, too close to the bar to hold on every CPU.
    steps, lr = 2000, 2e-2
    opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=0.0)
    schedule = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=steps)
    cfg = BCConfig()
    for _ in range(steps):
        loss = bc_losses(model, model(batch), batch, cfg)["loss"]
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        opt.step()
        schedule.step()
    with torch.no_grad():
        out = model.eval()(batch)
    waypoint_l1 = float((out["waypoints"] - batch["waypoints"]).abs().mean())
    path_l1 = float((out["path"] - batch["path"]).abs().mean())
    assert waypoint_l1 < 0.05, f"waypoint L1 {waypoint_l1:.3f} m"
    assert path_l1 < 0.05, f"path L1 {path_l1:.3f} m"
