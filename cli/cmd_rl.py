"""``plantrl finetune``: PPO fine-tuning of a BC run, with ``--set KEY=VALUE`` overrides of
``FinetuneConfig`` (parsed by ``plantrl/settings.py``, as every config file is)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from plantrl.cli.args import add_backend, add_device, int_list
from plantrl.rl_finetune.finetune import finetune
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.rewards import RewardConfig
from plantrl.rl_finetune.soup import RunsFailed
from plantrl.settings import override


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("finetune", help="PPO fine-tuning of a BC run (stable-baselines3), resumable")
    p.add_argument("--init", required=True, help="a BC run folder or PlanT checkpoint")
    p.add_argument("--out", required=True)
    p.add_argument(
        "--decisions", type=int, default=None, help="PPO env steps per run (default: the config's)"
    )
    p.add_argument(
        "--seeds",
        default=None,
        help="one PPO run per seed, e.g. 10,11,12 (the default): several train at once and the "
        "result is a mean of their weights (FinetuneConfig.soup: greedy on the validation split, "
        "or uniform); one seed: a single run",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a FinetuneConfig field, e.g. n_envs=4, sampler=plan, reward.post_crash=-0.2, "
        "vec_env=ray (the envs in Ray actors)",
    )
    add_backend(p, "where several seeds' runs and the soup's evaluations run")
    add_device(p)
    p.set_defaults(fn=cmd_finetune)


def finetune_config(settings: list[str], decisions: int | None, seeds: str | None) -> FinetuneConfig:
    """The defaults with the command line's changes. Two short spellings stay accepted:
    ``reward.TERM=W`` for ``reward.weights.TERM=W`` (``RewardConfig``'s own fields, such as
    ``reward.margin_m``, keep their name), and ``seed=N`` for ``seeds=[N]``."""
    items = [_long_spelling(s) for s in settings]
    if decisions is not None:
        items.append(f"total_decisions={decisions}")
    if seeds is not None:
        items.append(f"seeds={list(int_list('--seeds', seeds))}")
    return override(FinetuneConfig(), items)


def _long_spelling(item: str) -> str:
    key, sep, value = item.partition("=")
    own_field = key.removeprefix("reward.") in {f.name for f in dataclasses.fields(RewardConfig)}
    if key.startswith("reward.") and not key.startswith("reward.weights.") and not own_field:
        return "reward.weights." + item.removeprefix("reward.")
    return f"seeds=[{value}]" if key == "seed" and sep else item


def cmd_finetune(args: argparse.Namespace) -> int:
    cfg = finetune_config(args.set, args.decisions, args.seeds)
    try:
        result = finetune(Path(args.init), Path(args.out), cfg, backend=args.backend, device=args.device)
    except RunsFailed as err:  # the runs printed their own errors
        raise SystemExit(f"plantrl finetune: error: {err}") from None
    print(json.dumps({k: v for k, v in result.items() if k not in ("param_drift", "members")}))
    if len(cfg.seeds) > 1:
        soup = result["soup"]
        which = f"seeds {soup['kept']}, the greedy soup" if soup["soup"] == "greedy" else "all runs"
        print(f"wrote {args.out}/model.pt (the weight mean of {which}), {args.out}/seed_<n>/ (a run each)")
    else:
        print(f"wrote {args.out}/model.pt, {args.out}/ppo.zip, {args.out}/eval_history.jsonl, {args.out}/tb/")
    return 0
