"""``plantrl bench world | ppo | backends``: the speed benchmarks (``bench/``)."""

from __future__ import annotations

import argparse
import json

from plantrl.bench import backend_speed, ppo_speed, world_speed
from plantrl.cli.args import add_model_preset


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="speed benchmarks")
    p.add_argument("what", choices=["world", "ppo", "backends"])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--seconds", type=float, default=3.0, help="world: wall time per measurement (at least one episode)"
    )
    p.add_argument(
        "--episode-ticks", type=int, default=800, help="world: ticks per timed episode (800 = 40 s)"
    )
    add_model_preset(p)
    p.add_argument("--decisions", type=int, default=2048, help="ppo: env steps of our PPO")
    p.add_argument("--n-envs", type=int, default=2, help="ppo: parallel envs")
    p.add_argument("--vec-env", default="subproc", choices=["subproc", "dummy"])
    p.add_argument("--threads", type=int, default=2, help="ppo: torch threads of the learner")
    p.add_argument(
        "--critic-token", default="value", choices=["value", "plan"], help="ppo: what the critic reads"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--driver", default="expert", help="backends: the driver evaluated")
    p.add_argument("--routes", type=int, default=200, help="backends: short/test routes per run")
    p.add_argument("--workers", type=int, default=2, help="backends: worker processes or Ray CPUs")
    p.add_argument("--runs", type=int, default=3, help="backends: runs per backend")
    p.set_defaults(fn=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    if args.what == "backends":
        result = backend_speed.run(args.driver, args.routes, args.workers, args.runs)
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
