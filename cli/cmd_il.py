"""``plantrl collect``, ``dataset``, ``train-bc`` and ``dagger``: expert data and imitation."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from plantrl.cli.args import (
    add_backend,
    add_device,
    add_model_flags,
    add_model_preset,
    int_list,
    model_overrides,
)
from plantrl.il_pretrain.bc import BCConfig, train_bc
from plantrl.il_pretrain.collect import collect, dataset_info, recorded_split
from plantrl.il_pretrain.dagger import DAggerConfig, train_dagger
from plantrl.il_pretrain.distributed import Ranks
from plantrl.policies import checkpoint
from plantrl.policies.plant import resolve_device


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("collect", help="drive the expert over a suite split and record BC samples")
    p.add_argument("--suite", default="short")
    p.add_argument("--split", default="train")
    p.add_argument("--out", required=True)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--limit", type=int, default=None, help="only the first N routes")
    p.add_argument(
        "--learner",
        default="",
        help="a BC run or PlanT checkpoint that drives while the expert labels its states (DAgger)",
    )
    p.add_argument(
        "--map-raster",
        action="store_true",
        help="also record each sample's map raster, for models with the map token (slower, larger)",
    )
    add_backend(p)
    p.set_defaults(fn=cmd_collect)

    p = sub.add_parser("dataset", help="inspect a collected dataset")
    p.add_argument("action", choices=["info"])
    p.add_argument("dir")
    p.set_defaults(fn=cmd_dataset)

    p = sub.add_parser("train-bc", help="behaviour cloning of PlanT 2.0 on collected expert data")
    p.add_argument(
        "--data", required=True, nargs="+", help="one dataset, or several (expert + DAgger rounds)"
    )
    p.add_argument("--init", default="", help="start from this BC run's or checkpoint's weights")
    p.add_argument("--out", required=True)
    add_model_preset(p)
    p.add_argument("--epochs", type=int, default=None, help="default: as many as fit in --budget-min")
    p.add_argument("--steps", type=int, default=None, help="exact optimizer steps (over --epochs)")
    p.add_argument("--budget-min", type=float, default=25.0, help="minutes, loading included")
    p.add_argument("--batch-size", type=int, default=128)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--lr", type=float, default=None, help="AdamW's learning rate (default: BCConfig's)")
    add_model_flags(p)
    add_device(p)
    p.set_defaults(fn=cmd_train_bc)

    p = sub.add_parser(
        "dagger", help="behaviour cloning, then DAgger rounds: the model drives, the expert labels"
    )
    p.add_argument("--data", required=True, help="the expert dataset (plantrl collect --out)")
    p.add_argument("--out", required=True)
    add_model_preset(p)
    p.add_argument("--suite", default=None, help="the suite the rounds drive (default: the data's own)")
    p.add_argument("--split", default=None, help="its split (default: the data's own)")
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--budget-min", type=float, default=30.0, help="training minutes over all rounds")
    p.add_argument("--first-share", type=float, default=0.4, help="of the budget for BC on the expert data")
    p.add_argument("--routes", type=int, default=None, help="train routes driven per round (default all)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--lr", type=float, default=None, help="AdamW's learning rate (default: BCConfig's)")
    p.add_argument(
        "--stage-steps",
        default="",
        help="optimizer steps per stage instead of the budget, e.g. 1760,1084,1498 (BC, then each round)",
    )
    add_backend(p)
    add_model_flags(p)
    p.set_defaults(fn=cmd_dagger)


def cmd_collect(args: argparse.Namespace) -> int:
    result = collect(
        args.suite,
        args.split,
        Path(args.out),
        workers=args.workers,
        limit=args.limit,
        learner=Path(args.learner) if args.learner else None,
        map_raster=args.map_raster,
        backend=args.backend,
    )
    print(json.dumps({k: round(v, 2) if isinstance(v, float) else v for k, v in result.items()}))
    print(f"wrote {args.out}/index.json and {args.out}/shards/")
    return 0


def cmd_dataset(args: argparse.Namespace) -> int:
    print(dataset_info(Path(args.dir)))
    return 0


def _lr(args: argparse.Namespace) -> float:
    # None, not 0, means the default: --lr 0 meets BCConfig's lr > 0 check
    return BCConfig.lr if args.lr is None else args.lr


def cmd_train_bc(args: argparse.Namespace) -> int:
    cfg = BCConfig(
        model_preset=args.model_preset,
        epochs=args.epochs,
        budget_min=args.budget_min,
        steps=args.steps,
        seed=args.seed,
        batch_size=args.batch_size,
        lr=_lr(args),
    )
    init = checkpoint.resolve(Path(args.init)) if args.init else None
    result = train_bc(
        [Path(d) for d in args.data],
        Path(args.out),
        cfg,
        model_overrides=model_overrides(args),
        init=init,
        device=args.device,
    )
    ranks = Ranks.from_env(resolve_device(args.device))
    if ranks.main:  # under torchrun, rank 0 reports
        print(json.dumps({k: round(v, 4) if isinstance(v, float) else v for k, v in result.items()}))
        print(f"wrote {args.out}/model.pt, {args.out}/config.json, {args.out}/tb/")
    ranks.end()
    return 0


def cmd_dagger(args: argparse.Namespace) -> int:
    # the rounds drive the routes the expert data comes from, unless told otherwise
    suite, split = recorded_split(Path(args.data)) or (DAggerConfig.suite, DAggerConfig.split)
    cfg = DAggerConfig(
        suite=args.suite or suite,
        split=args.split or split,
        rounds=args.rounds,
        budget_min=args.budget_min,
        first_share=args.first_share,
        routes=args.routes,
        workers=args.workers,
        stage_steps=int_list("--stage-steps", args.stage_steps),
        backend=args.backend,
    )
    bc = BCConfig(model_preset=args.model_preset, seed=args.seed, lr=_lr(args))
    log = train_dagger(Path(args.data), Path(args.out), bc, cfg, model_overrides=model_overrides(args))
    for stage in log["stages"]:
        t = stage["train"]
        print(
            f"round {stage['round']}: {t['steps']} steps ({t['epochs']} epochs), val waypoints L1 "
            f"{t.get('waypoints_l1', float('nan')):.3f} m, path L1 {t.get('path_l1', float('nan')):.3f} m"
        )
    print(f"wrote {args.out}/model.pt and {args.out}/dagger.json")
    return 0
