"""How well 10 timed steps predict a BC step: consecutive batches (the old probe) against
random ones (what training draws). Usage: python scripts/experiments/probe_bias.py DATA [N]

Times N steps of each kind (default 40) on the `cpu` preset after 5 warm-up steps, and the
objects per batch that trim_padding keeps."""

from __future__ import annotations

import sys
import time

import torch

from plantrl.il_pretrain.bc import MAP, BCConfig, _train_step, route_keys, split_by_route, to_tensors
from plantrl.il_pretrain.collect import load_shards
from plantrl.policies.plant import PlanT, preset


def main(data_dir: str, n: int) -> None:
    cfg = BCConfig(preset="cpu")
    torch.set_num_threads(cfg.threads)
    raw = load_shards([data_dir])
    raw.pop(MAP, None)
    data = to_tensors(raw)
    train_idx, _ = split_by_route(route_keys(raw), cfg.val_fraction, cfg.seed)
    model = PlanT(preset("cpu"))
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr)
    gen = torch.Generator().manual_seed(0)
    order = torch.randperm(train_idx.size, generator=gen)
    bs = cfg.batch_size
    batches = {
        "consecutive": [torch.from_numpy(train_idx[k * bs : (k + 1) * bs]) for k in range(n)],
        "random": [torch.from_numpy(train_idx)[order[k * bs : (k + 1) * bs]] for k in range(n)],
    }
    for k in range(5):
        _train_step(model, opt, data, batches["random"][k], cfg, gen)
    for name, idxs in batches.items():
        objects = [int((data["object_class"][i] > 0).sum(1).max()) for i in idxs]
        start = time.perf_counter()
        for idx in idxs:
            _train_step(model, opt, data, idx, cfg, gen)
        per_step = (time.perf_counter() - start) / n
        print(f"{name:12s} {per_step:.3f} s/step, objects kept per batch {sum(objects) / n:.1f}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 40)
