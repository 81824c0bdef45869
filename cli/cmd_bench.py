"""``plantrl bench world | ppo | backends | schedule``: the speed benchmarks (``bench/``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from plantrl.bench import backend_speed, ppo_speed, schedule_speed, world_speed
from plantrl.cli.args import add_model_preset
from plantrl.cli.cmd_rl import finetune_config


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="speed benchmarks")
    p.add_argument("what", choices=["world", "ppo", "backends", "schedule"])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--seconds", type=float, default=3.0, help="world: wall time per measurement (at least one episode)"
    )
    p.add_argument(
        "--episode-ticks", type=int, default=800, help="world: ticks per timed episode (800 = 40 s)"
    )
    add_model_preset(p)
    p.add_argument("--decisions", type=int, default=2048, help="ppo: env steps of our PPO; schedule: per run")
    p.add_argument("--n-envs", type=int, default=2, help="ppo: parallel envs")
    p.add_argument("--vec-env", default="subproc", choices=["subproc", "dummy"])
    p.add_argument("--threads", type=int, default=2, help="ppo, schedule: torch threads of each learner")
    p.add_argument(
        "--critic-token", default="value", choices=["value", "plan"], help="ppo: what the critic reads"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--driver", default="expert", help="backends: the driver evaluated")
    p.add_argument("--routes", type=int, default=200, help="backends: short/test routes per run")
    p.add_argument("--workers", type=int, default=2, help="backends: worker processes or Ray CPUs")
    p.add_argument("--runs", type=int, default=3, help="backends: runs per backend")
    p.add_argument("--init", default=None, help="schedule: the BC run folder or PlanT checkpoint")
    p.add_argument("--seeds", default="10,11,12", help="schedule: one PPO run per seed, all trained at once")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="schedule: a FinetuneConfig override, as plantrl finetune takes it",
    )
    p.set_defaults(fn=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    if args.what == "backends":
        result = backend_speed.run(args.driver, args.routes, args.workers, args.runs)
    elif args.what == "schedule":
        if args.init is None:
            raise SystemExit("plantrl bench schedule: error: --init RUN_OR_CHECKPOINT is required")
        cfg = finetune_config(args.set, args.decisions, args.seeds)
        result = schedule_speed.run(Path(args.init), cfg, args.threads)
    elif args.what == "ppo":
        result = ppo_speed.run(
            args.model_preset, args.decisions, args.n_envs, args.vec_env, args.threads, args.critic_token
        )
    else:
        result = world_speed.run(seconds=args.seconds, seed=args.seed, episode_ticks=args.episode_ticks)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:28s} {value}")
    return 0
