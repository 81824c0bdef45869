"""PlanT 2.0: an object-centric planning transformer (tokens in, plan out).

Sequence: ``[learned query tokens] [map?] [speed limit] [route] [objects]`` (FACTS.md):

- each object class has its own ``Linear(6 -> hidden)`` over ``[x, y, yaw, speed, width,
  length]`` (ego frame, SI units, divided by fixed scales inside the model); padded object
  slots are masked out of attention;
- the route token is one ``Linear(40 -> hidden)`` over the 20 route points; the speed limit
  an ``Embedding(4, hidden)``; the optional SD-map token a ResNet-18-style encoder;
- ego speed is not an input (the paper found causal confusion with it).

Plan representations (the paper's study): ``WPS`` (8 waypoints for steering and speed),
``PATH`` (20 path points + a two-hot speed classifier), ``P+WP`` (20 path points for
steering, 8 waypoints for speed; the default). Generators: ``single_gru`` (one token
initialises a GRUCell, points autoregressive), ``multi_gru`` (a GRU over one query token
per point), ``multi_linear`` (one query token per point, a Linear to a delta, deltas summed;
the default). A forecasting head classifies every object's pose and speed 0.25 s later.
``path_base`` adds the path head's points to nothing (the paper's head, the default), to
the route centreline, or to the route's shape moved to start at the ego.

The encoder is written out (pre-norm blocks) so the last layer's attention weights can be
returned: PyTorch's fused encoder path does not give them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import torch
from torch import nn

from plantrl.envs.actors import ObjectClass
from plantrl.envs.controllers import N_PATH, N_WAYPOINTS, WAYPOINT_DT
from plantrl.envs.observation import OBJECT_RANGES, ROUTE_START, ROUTE_STEP, in_range
from plantrl.envs.route import SPEED_LIMITS_KMH

REPRESENTATIONS = ("WPS", "PATH", "P+WP")
GENERATORS = ("single_gru", "multi_gru", "multi_linear")
PATH_BASES = ("none", "route", "route_shape")
SPEED_BINS = (0.0, 4.0, 8.0, 10.0, 13.89, 16.0, 17.78, 20.0)  # m/s, PATH's two-hot classifier
TOKEN_CLASSES = (
    ObjectClass.VEHICLE,
    ObjectClass.PEDESTRIAN,
    ObjectClass.STATIC,
    ObjectClass.STOP_SIGN,
    ObjectClass.TRAFFIC_LIGHT,
    ObjectClass.EMERGENCY,
)
OBJECT_SCALE = (50.0, 50.0, 3.1416, 20.0, 5.0, 5.0)  # x, y, yaw, speed, width, length
ROUTE_SCALE = 20.0
# forecasting bins (FACTS.md): x over the longer front range, y, yaw, speed 0..120 km/h
FORECAST_BINS = {
    "x": (192, -50.0, 100.0),
    "y": (128, -50.0, 50.0),
    "yaw": (32, -3.1416, 3.1416),
    "speed": (32, 0.0, 120 / 3.6),
}
GRU_HIDDEN = 64
# what the model reads of an observation (``collided`` only with ``crash_response``)
INPUT_KEYS = ("objects", "object_class", "route", "speed_limit", "map", "collided")


@dataclass(frozen=True)
class ModelConfig:
    hidden: int = 128
    layers: int = 4
    heads: int = 4
    ffn: int = 512
    dropout: float = 0.1
    max_objects: int = 40
    representation: str = "P+WP"
    generator: str = "multi_linear"
    map_token: bool = False
    map_width: int = 32  # channels of the map encoder's first stage (ResNet-18: 64)
    forecast: bool = True
    # What the path head's points are added to (PATH_BASES): nothing (the paper's head), the
    # route centreline, or the route's shape moved to start at the ego. See docs/plant.md.
    path_base: str = "none"
    # The objects the model may see (envs.observation.OBJECT_RANGES). The env always sends
    # PlanT 2.0's ellipse; "circle30" masks every token beyond 30 m, for the paper's
    # ablation with the original PlanT's range, in training and driving alike.
    object_range: str = "ellipse"
    # A learned reaction to the ``collided`` observation (see ``crash_adjusted``): off for BC,
    # whose expert data holds no post-crash driving; PPO fine-tuning turns it on by default
    # (``FinetuneConfig.crash_response``).
    crash_response: bool = False

    def __post_init__(self) -> None:
        if self.representation not in REPRESENTATIONS:
            raise ValueError(
                f"ModelConfig.representation must be one of {REPRESENTATIONS}, got {self.representation!r}"
            )
        if self.path_base not in PATH_BASES:
            raise ValueError(f"ModelConfig.path_base must be one of {PATH_BASES}, got {self.path_base!r}")
        if self.object_range not in OBJECT_RANGES:
            raise ValueError(
                f"ModelConfig.object_range must be one of {OBJECT_RANGES}, got {self.object_range!r}"
            )
        if self.generator not in GENERATORS:
            raise ValueError(f"ModelConfig.generator must be one of {GENERATORS}, got {self.generator!r}")
        if self.hidden % self.heads:
            raise ValueError(f"ModelConfig.hidden ({self.hidden}) must be divisible by heads ({self.heads})")
        for name in ("hidden", "layers", "heads", "ffn", "max_objects", "map_width"):
            if getattr(self, name) < 1:
                raise ValueError(f"ModelConfig.{name} must be >= 1, got {getattr(self, name)}")
        if not 0 <= self.dropout < 1:
            raise ValueError(f"ModelConfig.dropout must be in [0, 1), got {self.dropout}")

    @property
    def has_path(self) -> bool:
        return self.representation in ("PATH", "P+WP")

    @property
    def has_waypoints(self) -> bool:
        return self.representation in ("WPS", "P+WP")


MODEL_PRESETS = {
    "tiny": ModelConfig(hidden=32, layers=2, heads=2, ffn=64, dropout=0.0),
    "cpu": ModelConfig(hidden=128, layers=4, heads=4, ffn=512),
    # no dropout: the main job trains it for about 5 epochs, where dropout did not lower the
    # validation loss (9.23 with it, 8.96 without, after 444 steps), and drawing its masks
    # took a quarter of each training step on a 2-core CPU (docs/ppo.md, "The main job")
    "quick": ModelConfig(hidden=64, layers=2, heads=4, ffn=256, dropout=0.0),
    # bert-medium: 8 layers, 512 hidden, 8 heads, FFN 2048 (the paper's size)
    "paper": ModelConfig(hidden=512, layers=8, heads=8, ffn=2048, map_token=True, map_width=64),
}


def resolve_device(name: str) -> torch.device:
    """``auto``: the GPU when torch sees one, else the CPU; ``cpu``; ``cuda`` (checked)."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda: torch sees no GPU (this torch build is CPU-only, or none is there)")
    if name not in ("cpu", "cuda"):
        raise ValueError(f"--device must be auto, cpu or cuda, got {name!r}")
    return torch.device(name)


def model_preset(name: str, **overrides: object) -> ModelConfig:
    if name not in MODEL_PRESETS:
        raise ValueError(f"unknown model preset {name!r}; known: {sorted(MODEL_PRESETS)}")
    return dataclasses.replace(MODEL_PRESETS[name], **overrides)  # type: ignore[arg-type]


class Block(nn.Module):
    """A pre-norm transformer encoder layer that can return its attention weights."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(cfg.hidden)
        self.attn = nn.MultiheadAttention(cfg.hidden, cfg.heads, dropout=cfg.dropout, batch_first=True)
        self.norm2 = nn.LayerNorm(cfg.hidden)
        self.ffn = nn.Sequential(
            nn.Linear(cfg.hidden, cfg.ffn), nn.GELU(), nn.Dropout(cfg.dropout), nn.Linear(cfg.ffn, cfg.hidden)
        )
        self.drop = nn.Dropout(cfg.dropout)

    def forward(self, x: torch.Tensor, pad: torch.Tensor, need_weights: bool = False):
        h = self.norm1(x)
        out, weights = self.attn(
            h, h, h, key_padding_mask=pad, need_weights=need_weights, average_attn_weights=True
        )
        x = x + self.drop(out)
        x = x + self.drop(self.ffn(self.norm2(x)))
        return x, weights


class MapEncoder(nn.Module):
    """ResNet-18-style: a stem, then 4 stages of 2 basic residual blocks, pooled to a token."""

    def __init__(self, width: int, hidden: int, classes: int = 4) -> None:
        super().__init__()
        self.classes = classes
        self.stem = nn.Sequential(
            nn.Conv2d(classes, width, 7, 2, 3, bias=False),
            nn.BatchNorm2d(width),
            nn.ReLU(),
            nn.MaxPool2d(3, 2, 1),
        )
        blocks, c = [], width
        for stage in range(4):
            out = width * 2**stage
            for k in range(2):
                blocks.append(_BasicBlock(c, out, stride=2 if (k == 0 and stage > 0) else 1))
                c = out
        self.blocks = nn.Sequential(*blocks)
        self.head = nn.Linear(c, hidden)

    def forward(self, raster: torch.Tensor) -> torch.Tensor:
        x = (
            nn.functional.one_hot(raster.long().clamp(0, self.classes - 1), self.classes)
            .permute(0, 3, 1, 2)
            .float()
        )
        x = self.blocks(self.stem(x))
        return self.head(x.mean(dim=(2, 3)))


class _BasicBlock(nn.Module):
    def __init__(self, c_in: int, c_out: int, stride: int) -> None:
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False),
            nn.BatchNorm2d(c_out),
            nn.ReLU(),
            nn.Conv2d(c_out, c_out, 3, 1, 1, bias=False),
            nn.BatchNorm2d(c_out),
        )
        self.skip = (
            nn.Identity()
            if stride == 1 and c_in == c_out
            else nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride, bias=False), nn.BatchNorm2d(c_out))
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.body(x) + self.skip(x))


class PointHead(nn.Module):
    """``n`` 2-D points from query-token features, by one of the three generators."""

    def __init__(self, cfg: ModelConfig, n: int) -> None:
        super().__init__()
        self.n, self.generator = n, cfg.generator
        if cfg.generator == "multi_linear":
            self.out = nn.Linear(cfg.hidden, 2)
        elif cfg.generator == "multi_gru":
            self.gru = nn.GRU(cfg.hidden, GRU_HIDDEN, batch_first=True)
            self.out = nn.Linear(GRU_HIDDEN, 2)
        else:
            self.init = nn.Linear(cfg.hidden, GRU_HIDDEN)
            self.cell = nn.GRUCell(2, GRU_HIDDEN)
            self.out = nn.Linear(GRU_HIDDEN, 2)

    @property
    def tokens(self) -> int:
        return 1 if self.generator == "single_gru" else self.n

    def forward(self, q: torch.Tensor) -> torch.Tensor:
        """``q``: (B, tokens, H) query outputs -> (B, n, 2) points (cumulative deltas)."""
        if self.generator == "multi_linear":
            return torch.cumsum(self.out(q), dim=1)
        if self.generator == "multi_gru":
            h, _ = self.gru(q)
            return torch.cumsum(self.out(h), dim=1)
        h = torch.tanh(self.init(q[:, 0]))
        point = torch.zeros(q.shape[0], 2, device=q.device, dtype=q.dtype)
        points = []
        for _ in range(self.n):
            h = self.cell(point, h)
            point = point + self.out(h)
            points.append(point)
        return torch.stack(points, dim=1)


class PlanT(nn.Module):
    """Tokens -> plan. ``forward`` takes a dict of batched tensors shaped like the env's
    observation (``objects`` (B, N, 6), ``object_class`` (B, N), ``route`` (B, 20, 2),
    ``speed_limit`` (B, 1), optionally ``map`` (B, 128, 128)) and returns a dict with
    ``path`` (B, 20, 2) and ``waypoints`` (B, 8, 2) in the ego frame (metres), plus the raw
    head outputs the losses need."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        h = cfg.hidden
        self.object_embed = nn.ModuleList([nn.Linear(6, h) for _ in TOKEN_CLASSES])
        self.route_embed = nn.Linear(2 * N_PATH, h)
        self.speed_embed = nn.Embedding(len(SPEED_LIMITS_KMH), h)
        self.map_encoder = MapEncoder(cfg.map_width, h) if cfg.map_token else None
        self.path_head = PointHead(cfg, N_PATH) if cfg.has_path else None
        self.wp_head = PointHead(cfg, N_WAYPOINTS) if cfg.has_waypoints else None
        self.speed_head = nn.Linear(h, len(SPEED_BINS)) if cfg.representation == "PATH" else None
        n_query = sum(head.tokens for head in (self.path_head, self.wp_head) if head is not None)
        n_query += 1 if self.speed_head is not None else 0
        self.n_query = n_query
        self.query = nn.Parameter(torch.randn(1, n_query, h) * 0.02)
        self.type_embed = nn.Embedding(5, h)  # query, map, speed limit, route, object
        self.blocks = nn.ModuleList([Block(cfg) for _ in range(cfg.layers)])
        self.norm = nn.LayerNorm(h)
        if cfg.forecast:
            self.forecast_heads = nn.ModuleDict(
                {k: nn.Linear(h, n) for k, (n, _, _) in FORECAST_BINS.items()}
            )
        # (log gain, offset m/s) of the affine map of the plan's target speed while
        # ``collided`` is set (``crash_adjusted``). It starts at (0, 0), the identity, so the
        # model plans exactly as without it until PPO moves it.
        self.crash_speed_map = nn.Parameter(torch.zeros(2)) if cfg.crash_response else None
        self.object_scale: torch.Tensor
        self.speed_bins: torch.Tensor
        self.token_classes: torch.Tensor
        self.register_buffer("object_scale", torch.tensor(OBJECT_SCALE), persistent=False)
        self.register_buffer("speed_bins", torch.tensor(SPEED_BINS), persistent=False)
        self.register_buffer("token_classes", torch.tensor([int(c) for c in TOKEN_CLASSES]), persistent=False)

    def embed(
        self, obs: dict[str, torch.Tensor], queries: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Tokens (B, T, H) and their padding mask (B, T). ``queries`` (1, Q, H): other
        query tokens in place of the plan's (the PPO critic's value token)."""
        queries = self.query if queries is None else queries
        objects = obs["objects"].float() / self.object_scale
        cls = obs["object_class"].long()
        b, n, _ = objects.shape
        tokens = torch.zeros(b, n, self.cfg.hidden, device=objects.device, dtype=objects.dtype)
        for k, c in enumerate(TOKEN_CLASSES):
            mask = (cls == int(c)).unsqueeze(-1)
            tokens = tokens + mask * self.object_embed[k](objects)
        pad_objects = ~self.object_visible(obs)
        route = self.route_embed(obs["route"].float().reshape(b, -1) / ROUTE_SCALE).unsqueeze(1)
        speed = self.speed_embed(obs["speed_limit"].long().reshape(b)).unsqueeze(1)
        parts = [queries.expand(b, -1, -1) + self.type_embed.weight[0]]
        pads = [torch.zeros(b, queries.shape[1], dtype=torch.bool, device=cls.device)]
        if self.map_encoder is not None:
            parts.append(self.map_encoder(obs["map"]).unsqueeze(1) + self.type_embed.weight[1])
            pads.append(torch.zeros(b, 1, dtype=torch.bool, device=cls.device))
        parts += [
            speed + self.type_embed.weight[2],
            route + self.type_embed.weight[3],
            tokens + self.type_embed.weight[4],
        ]
        pads += [torch.zeros(b, 2, dtype=torch.bool, device=cls.device), pad_objects]
        return torch.cat(parts, dim=1), torch.cat(pads, dim=1)

    def object_visible(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """(B, N) bool: the object tokens the model reads (a real class, and in its range)."""
        cls = obs["object_class"].long()
        visible = torch.isin(cls, self.token_classes)
        if self.cfg.object_range != "ellipse":  # the env's own range: nothing more to mask
            visible &= in_range(obs["objects"][..., :2].float(), self.cfg.object_range)
        return visible

    @property
    def object_offset(self) -> int:
        """Index of the first object token in the sequence."""
        return self.n_query + (1 if self.map_encoder is not None else 0) + 2

    def encode(
        self, obs: dict[str, torch.Tensor], need_attention: bool = False, queries: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The encoded sequence (B, T, H) after the final norm, and the last layer's
        attention weights (B, T, T) when asked for. The query tokens (the plan's, or
        ``queries``) come first."""
        x, pad = self.embed(obs, queries)
        weights = None
        for i, block in enumerate(self.blocks):
            last = i == len(self.blocks) - 1
            x, w = block(x, pad, need_weights=need_attention and last)
            if w is not None:
                weights = w
        return self.norm(x), weights

    def forward(
        self, obs: dict[str, torch.Tensor], need_attention: bool = False, isolate_crash_rows: bool = False
    ) -> dict[str, torch.Tensor]:
        """The plan (and forecasts) of a batch. ``isolate_crash_rows`` (fine-tuning with a
        crash response only) gives the same values, but in the rows where ``collided`` is set
        the head's plan enters as a constant: gradients from those rows reach the crash
        response's two numbers and nothing else of the network."""
        x, weights = self.encode(obs, need_attention)
        q = x[:, : self.n_query]
        out: dict[str, torch.Tensor] = {}
        k = 0
        if self.path_head is not None:
            out["path"] = self.path_head(q[:, k : k + self.path_head.tokens])
            if self.cfg.path_base != "none":
                base = route_at_path_stations(obs["route"].float())
                if self.cfg.path_base == "route_shape":
                    base = base - base[:, :1]
                out["path"] = out["path"] + base
            k += self.path_head.tokens
        if self.wp_head is not None:
            out["waypoints"] = self.wp_head(q[:, k : k + self.wp_head.tokens])
            k += self.wp_head.tokens
        if self.speed_head is not None:
            out["speed_logits"] = self.speed_head(q[:, k])
            out["target_speed"] = (torch.softmax(out["speed_logits"], -1) * self.speed_bins).sum(-1)
        if self.cfg.forecast:
            objects = x[:, self.object_offset :]
            for name, head in self.forecast_heads.items():
                out[f"forecast_{name}"] = head(objects)
        if "path" not in out:
            out["path"] = path_from_waypoints(out["waypoints"])
        if "waypoints" not in out:
            out["waypoints"] = waypoints_from_path(out["path"], out["target_speed"])
        if self.crash_speed_map is not None:
            if "collided" not in obs:
                raise KeyError("a PlanT with crash_response needs the 'collided' observation key")
            if isolate_crash_rows:
                crashed = collided_rows(obs["collided"]).view(-1, 1, 1)
                for key in ("path", "waypoints"):
                    out[key] = torch.where(crashed, out[key].detach(), out[key])
            out["waypoints"] = crash_adjusted(out["waypoints"], obs["collided"], self.crash_speed_map)
        if need_attention:
            assert weights is not None
            # how much the plan queries attend to each object token, averaged over queries
            out["object_attention"] = weights[:, : self.n_query, self.object_offset :].mean(dim=1)
        return out


def collided_rows(collided: torch.Tensor) -> torch.Tensor:
    """(B,) bool from the ``collided`` observation (B, 1): the rows after an unstopped crash."""
    return collided.reshape(-1) > 0.5


def crash_adjusted(waypoints: torch.Tensor, collided: torch.Tensor, speed_map: torch.Tensor) -> torch.Tensor:
    """Waypoints (B, 8, 2) scaled about the ego so that, where ``collided`` (B, 1) is set,
    their target speed v (PDM-Lite's: |wp[3] - wp[2]| x 4 Hz) becomes
    ``relu(v exp(log_gain) + offset)``, with ``speed_map = (log_gain, offset)``.

    Why two numbers: a gain alone (a factor) did not learn to stop in 30 720 decisions, and
    an offset alone leaves a fast plan driving (-6 m/s turns 10 m/s into 4). Together, a
    negative offset brings every plan below some speed to exactly 0 and the gain slows the
    rest (docs/ppo.md). A scale rather than a shift of the waypoints, so
    that a stop puts them all at the ego instead of reversing a plan, which the controller
    would read as speed. The path is left as it is: steering does not change. At
    ``speed_map == (0, 0)`` the result is the input, bit for bit."""
    v = ((waypoints[:, 3] - waypoints[:, 2]).norm(dim=-1) / WAYPOINT_DT).clamp_min(1e-3)
    scale = torch.relu(v * speed_map[0].exp() + speed_map[1]) / v
    scale = torch.where(collided_rows(collided), scale, torch.ones_like(scale))
    return waypoints * scale.view(-1, 1, 1)


def route_at_path_stations(route: torch.Tensor) -> torch.Tensor:
    """The route token's centreline (B, N_ROUTE, 2), points ROUTE_STEP apart from
    ROUTE_START ahead, read at the path's stations (B, N_PATH, 2): 1 m apart from the ego's
    projection on the route. Linear between points; before the first, the parabola through
    the first three (a chord would cut 0.1 m inside a 45 m bend)."""
    j = (torch.arange(N_PATH, dtype=route.dtype, device=route.device) - ROUTE_START) / ROUTE_STEP
    lo = j.floor().clamp(0, route.shape[1] - 2)
    t = (j - lo).view(1, -1, 1)
    lo_i = lo.long()
    a, b = route[:, lo_i], route[:, lo_i + 1]
    linear = a + t * (b - a)
    u = j.view(1, -1, 1)  # Lagrange weights of route points 0, 1, 2 at index u
    r0, r1, r2 = route[:, None, 0], route[:, None, 1], route[:, None, 2]
    parabola = r0 * (u - 1) * (u - 2) / 2 - r1 * u * (u - 2) + r2 * u * (u - 1) / 2
    return torch.where(u < 0, parabola, linear)


def trim_padding(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Drop the object slots that are padding in every sample of the batch (labels too).
    Real objects come first in each row (the observation's order) and a scene holds about 5
    of the 40 slots, so this cuts the attention cost several-fold; masked keys add nothing
    to attention, so the outputs stay the same up to float rounding."""
    n = max(1, int((batch["object_class"] > 0).sum(1).max()))
    out = dict(batch)
    for key in ("objects", "object_class", "forecast", "forecast_mask"):
        if key in out:
            out[key] = out[key][:, :n]
    return out


def plan_vector(out: dict[str, torch.Tensor]) -> torch.Tensor:
    """The env's action from a PlanT output: path rows, then waypoint rows (B, 56)."""
    b = out["path"].shape[0]
    return torch.cat([out["path"].reshape(b, -1), out["waypoints"].reshape(b, -1)], dim=1)


def points_along(pts: torch.Tensor, dist: torch.Tensor) -> torch.Tensor:
    """Points at arc lengths ``dist`` (B, K) along polylines ``pts`` (B, P, 2), extended
    straight on past their ends."""
    seg = pts[:, 1:] - pts[:, :-1]
    length = seg.norm(dim=-1).clamp_min(1e-6)
    cum = torch.cat([torch.zeros_like(length[:, :1]), torch.cumsum(length, 1)], dim=1)
    idx = torch.searchsorted(cum[:, 1:].contiguous(), dist.contiguous()).clamp(max=seg.shape[1] - 1)
    base = torch.gather(cum, 1, idx)
    start = torch.gather(pts, 1, idx.unsqueeze(-1).expand(-1, -1, 2))
    direction = torch.gather(seg / length.unsqueeze(-1), 1, idx.unsqueeze(-1).expand(-1, -1, 2))
    return start + direction * (dist - base).unsqueeze(-1)


def path_from_waypoints(wps: torch.Tensor) -> torch.Tensor:
    """WPS: 20 points 1 m apart along origin -> waypoints."""
    pts = torch.cat([torch.zeros_like(wps[:, :1]), wps], dim=1)
    s = torch.arange(N_PATH, device=wps.device, dtype=wps.dtype).expand(wps.shape[0], -1)
    return points_along(pts, s)


def waypoints_from_path(path: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
    """PATH: 8 waypoints along the path at constant ``speed`` (m/s), 0.25 s apart."""
    t = 0.25 * torch.arange(1, N_WAYPOINTS + 1, device=path.device, dtype=path.dtype)
    return points_along(path, speed.unsqueeze(-1) * t)
