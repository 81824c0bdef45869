"""The ``plantrl`` command. Each sub-command parses its arguments, calls one library
function and prints where its results went."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from plantrl import atomic


def _env_config(args: argparse.Namespace) -> dict:
    if getattr(args, "scenario", None):
        return {"scenario": args.scenario}
    cfg: dict = {"scene": args.scene}
    if args.scene_kwargs:
        try:
            cfg["scene_kwargs"] = json.loads(args.scene_kwargs)
        except json.JSONDecodeError as exc:
            raise SystemExit(f"--scene-kwargs is not valid JSON: {exc}") from None
    return cfg


def cmd_render(args: argparse.Namespace) -> int:
    from plantrl.envs.drive import render_scene

    written = render_scene(
        _env_config(args), seed=args.seed, out=Path(args.out), gif=Path(args.gif) if args.gif else None
    )
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def cmd_drive(args: argparse.Namespace) -> int:
    from plantrl.envs.drive import drive_scripted

    summary = drive_scripted(
        _env_config(args), seed=args.seed, speed=args.speed, out_dir=Path(args.out), gif=not args.no_gif
    )
    print(json.dumps(summary["result"], indent=2))
    print(
        f"wrote {args.out}/events.json, {args.out}/summary.md, {args.out}/final.png"
        + ("" if args.no_gif else f", {args.out}/episode.gif")
    )
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    from plantrl.envs import scenario_cli

    if args.action == "list":
        print(scenario_cli.list_text())
    elif args.action == "show":
        if not args.target:
            raise SystemExit("plantrl scenarios show FILE: give a scenario file or family name")
        print(scenario_cli.show_text(args.target, args.seed))
    else:
        if not args.target:
            raise SystemExit("plantrl scenarios suite NAME --split SPLIT: give a suite name")
        print(scenario_cli.suite_text(args.target, args.split))
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from plantrl.eval.benchmark import compare, evaluate

    if args.compare:
        result = compare(Path(args.compare[0]), Path(args.compare[1]))
        print(json.dumps(result, indent=2))
        return 0
    if not args.driver or not args.out:
        raise SystemExit("plantrl evaluate: give --driver and --out (or --compare A B)")
    summary = evaluate(
        args.driver, args.suite, args.split, Path(args.out), workers=args.workers, limit=args.limit
    )
    keys = ("ds", "rc", "is", "nds", "success_rate", "post_crash_m")
    print(
        json.dumps(
            {k: round(summary[k], 3) for k in keys} | {"collisions_per_km": summary["collisions_per_km"]}
        )
    )
    print(f"wrote {args.out}/summary.json, {args.out}/results.md, {args.out}/routes.jsonl")
    return 0


def cmd_trace(args: argparse.Namespace) -> int:
    from plantrl.eval.trace import summary_line, table, trace_route, write_csv

    if args.every < 1:
        raise SystemExit(f"plantrl trace: --every must be >= 1, got {args.every}")
    rows = trace_route(args.driver, args.scenario, args.seed)
    print(table(rows, every=args.every))
    print(summary_line(rows))
    if args.csv:
        write_csv(rows, Path(args.csv))
        print(f"wrote {args.csv}")
    return 0


def cmd_collect(args: argparse.Namespace) -> int:
    from plantrl.il_pretrain.collect import collect

    learner = Path(args.learner) if args.learner else None
    result = collect(
        args.suite,
        args.split,
        Path(args.out),
        workers=args.workers,
        limit=args.limit,
        learner=learner,
        map_raster=args.map_raster,
    )
    print(json.dumps({k: round(v, 2) if isinstance(v, float) else v for k, v in result.items()}))
    print(f"wrote {args.out}/index.json and {args.out}/shards/")
    return 0


def cmd_dataset(args: argparse.Namespace) -> int:
    from plantrl.il_pretrain.collect import dataset_info

    print(dataset_info(Path(args.dir)))
    return 0


def _model_overrides(args: argparse.Namespace) -> dict[str, object]:
    """The model flags given on the command line; the rest come from the preset."""
    names = ("representation", "generator", "path_base", "object_range", "map_width")
    out: dict[str, object] = {k: getattr(args, k) for k in names if getattr(args, k, "")}
    if getattr(args, "map_token", False):
        out["map_token"] = True
    return out


def _int_list(flag: str, text: str) -> tuple[int, ...]:
    try:
        return tuple(int(x) for x in text.split(",")) if text else ()
    except ValueError:
        raise SystemExit(f"{flag}: expected integers separated by commas, got {text!r}") from None


def _add_model_flags(p: argparse.ArgumentParser) -> None:
    # The choices copy policies.plant.PATH_BASES and envs.observation.OBJECT_RANGES: importing
    # those would load torch and highway-env at every CLI start. ModelConfig checks the names
    # again.
    p.add_argument(
        "--path-base",
        default="",
        choices=("", "none", "route", "route_shape"),
        help="what the path head adds to: none, route or route_shape (default: the preset's)",
    )
    p.add_argument(
        "--object-range",
        default="",
        choices=("", "ellipse", "circle30"),
        help="objects the model sees: PlanT 2.0's ellipse or the original 30 m circle (default: ellipse)",
    )
    p.add_argument(
        "--map-token",
        action="store_true",
        help="add the map token (a ResNet-18-style raster encoder); the data needs collect --map-raster",
    )
    p.add_argument(
        "--map-width",
        type=int,
        default=0,
        help="the map encoder's first-stage channels (default: the preset's)",
    )


def cmd_dagger(args: argparse.Namespace) -> int:
    from plantrl.il_pretrain.bc import BCConfig
    from plantrl.il_pretrain.dagger import DAggerConfig, train_dagger

    cfg = DAggerConfig(
        rounds=args.rounds,
        budget_min=args.budget_min,
        first_share=args.first_share,
        routes=args.routes,
        workers=args.workers,
        stage_steps=_int_list("--stage-steps", args.stage_steps),
    )
    bc = BCConfig(preset=args.preset, seed=args.seed, lr=BCConfig.lr if args.lr is None else args.lr)
    log = train_dagger(Path(args.data), Path(args.out), bc, cfg, model_overrides=_model_overrides(args))
    for stage in log["stages"]:
        t = stage["train"]
        print(
            f"round {stage['round']}: {t['steps']} steps ({t['epochs']} epochs), val waypoints L1 "
            f"{t.get('waypoints_l1', float('nan')):.3f} m, path L1 {t.get('path_l1', float('nan')):.3f} m"
        )
    print(f"wrote {args.out}/model.pt and {args.out}/dagger.json")
    return 0


def cmd_train_bc(args: argparse.Namespace) -> int:
    from plantrl.il_pretrain.bc import BCConfig, train_bc
    from plantrl.policies import checkpoint

    cfg = BCConfig(
        preset=args.preset,
        epochs=args.epochs,
        budget_min=args.budget_min,
        steps=args.steps,
        seed=args.seed,
        batch_size=args.batch_size,
        lr=BCConfig.lr if args.lr is None else args.lr,
    )
    init = checkpoint.resolve(Path(args.init)) if args.init else None
    result = train_bc(
        [Path(d) for d in args.data], Path(args.out), cfg, model_overrides=_model_overrides(args), init=init
    )
    print(json.dumps({k: round(v, 4) if isinstance(v, float) else v for k, v in result.items()}))
    print(f"wrote {args.out}/model.pt, {args.out}/config.json, {args.out}/tb/")
    return 0


def cmd_finetune(args: argparse.Namespace) -> int:
    import dataclasses

    from plantrl.rl_finetune.averaged import RunsFailed
    from plantrl.rl_finetune.ppo import FinetuneConfig, finetune
    from plantrl.rl_finetune.rewards import RewardConfig

    overrides: dict[str, object] = {}
    weights: dict[str, float] = {}
    for item in args.set or []:
        key, _, value = item.partition("=")
        if not value:
            raise SystemExit(f"--set {item!r}: expected KEY=VALUE")
        if key.startswith("reward."):  # a reward term's weight: reward.post_crash=-0.2
            try:
                weights[key.removeprefix("reward.")] = float(value)
            except ValueError:
                raise SystemExit(f"--set {item!r}: a reward weight must be a number") from None
            continue
        if key == "reward":
            raise SystemExit("--set: give reward weights one by one, as reward.TERM=WEIGHT")
        if key == "seed":  # one run with this seed, as in the commands from before ``seeds``
            key, value = "seeds", f"[{value}]"
        try:
            overrides[key] = json.loads(value)  # numbers, true/false
        except json.JSONDecodeError:
            overrides[key] = value  # plain strings: sampler=plan
    known = {f.name for f in dataclasses.fields(FinetuneConfig)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise SystemExit(f"--set: unknown FinetuneConfig fields {unknown}; known: {sorted(known)}")
    if args.decisions is not None:
        overrides["total_decisions"] = args.decisions
    if args.seeds is not None:
        overrides["seeds"] = _int_list("--seeds", args.seeds)
    if weights:
        try:
            overrides["reward"] = RewardConfig.with_weights(**weights)
        except ValueError as err:
            raise SystemExit(f"--set: {err}") from None
    cfg = FinetuneConfig(**overrides)  # type: ignore[arg-type]
    try:
        result = finetune(Path(args.init), Path(args.out), cfg)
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


def cmd_probe(args: argparse.Namespace) -> int:
    from plantrl.eval.probes import PROBES, run_probes

    names = list(PROBES) if args.name == "all" else [args.name]
    if not args.driver:
        raise SystemExit("plantrl probe NAME: give at least one --driver")
    run_probes(names, args.driver, Path(args.out), seeds=args.seeds)
    print(f"wrote {args.out}/<probe>/rows.csv, plot.png, probe.json, frames/")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from plantrl.eval.report import write_report

    path = write_report(
        [Path(d) for d in args.runs],
        Path(args.probes) if args.probes else None,
        Path(args.out),
        args.baseline,
    )
    print(f"wrote {path}")
    return 0


def cmd_pipeline(args: argparse.Namespace) -> int:
    from plantrl.pipeline import run_pipeline

    result = run_pipeline(args.preset, Path(args.out))
    print(json.dumps(result["eval"], indent=2))
    print(f"wrote {args.out}/report.md, {args.out}/pipeline.json, {args.out}/eval/*/summary.json")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    if args.what == "ppo":
        from plantrl.rl_finetune.benchmark import run as run_ppo

        result = run_ppo(
            args.preset, args.decisions, args.n_envs, args.vec_env, args.threads, args.critic_token
        )
    else:
        from plantrl.envs.benchmark import run

        result = run(seconds=args.seconds, seed=args.seed, episode_ticks=args.episode_ticks)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:28s} {value}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="plantrl", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    def scene_args(p: argparse.ArgumentParser) -> None:
        from plantrl.envs.catalog import SCENES

        p.add_argument("--scene", default="two_way", choices=sorted(SCENES), help="scene builder")
        p.add_argument(
            "--scene-kwargs", default="", help="builder arguments as JSON, e.g. '{\"curved\": true}'"
        )
        p.add_argument("--seed", type=int, default=0)

    p = sub.add_parser("render", help="draw a scene's first frame to a PNG (and an episode to a GIF)")
    p.add_argument(
        "scenario", nargs="?", default="", help="a scenario file or packaged family (else --scene)"
    )
    scene_args(p)
    p.add_argument("--out", default="scene.png")
    p.add_argument(
        "--gif", default="", help="also drive an episode with the scripted plan and write this GIF"
    )
    p.set_defaults(fn=cmd_render)

    p = sub.add_parser("drive", help="drive a scene with a scripted route-following plan")
    scene_args(p)
    p.add_argument("--speed", type=float, default=8.0, help="scripted cruise speed, m/s")
    p.add_argument("--out", default="out/drive")
    p.add_argument("--no-gif", action="store_true", help="skip the animated GIF")
    p.set_defaults(fn=cmd_drive)

    p = sub.add_parser("scenarios", help="scenario families, files and suites")
    p.add_argument("action", choices=["list", "show", "suite"])
    p.add_argument("target", nargs="?", default="", help="a scenario file or family (show), a suite (suite)")
    p.add_argument("--seed", type=int, default=0, help="the seed to resolve random elements with (show)")
    p.add_argument("--split", default="test", help="train, val, test or probe (suite)")
    p.set_defaults(fn=cmd_scenarios)

    p = sub.add_parser("evaluate", help="closed-loop benchmark of a driver over a suite")
    p.add_argument("--driver", default="", help="expert, lane-follower, bc:RUN or ppo:RUN")
    p.add_argument("--suite", default="short")
    p.add_argument("--split", default="test")
    p.add_argument("--out", default="")
    p.add_argument("--workers", type=int, default=2, help="worker processes")
    p.add_argument("--limit", type=int, default=None, help="only the first N routes (smoke runs)")
    p.add_argument(
        "--compare", nargs=2, metavar=("A", "B"), help="paired DS comparison of two result folders"
    )
    p.set_defaults(fn=cmd_evaluate)

    p = sub.add_parser("trace", help="one episode of one driver, decision by decision")
    p.add_argument("scenario", help="a scenario file or packaged family, e.g. invading_turn")
    p.add_argument("--driver", required=True, help="expert, lane-follower, bc:RUN or ppo:RUN")
    p.add_argument("--seed", type=int, default=300_000, help="the route's seed (test seeds start at 300000)")
    p.add_argument("--every", type=int, default=4, help="print every N-th decision (collisions always)")
    p.add_argument("--csv", default="", help="also write every decision to this CSV file")
    p.set_defaults(fn=cmd_trace)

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
    p.add_argument("--preset", default="cpu", help="tiny, quick, cpu or paper")
    p.add_argument("--epochs", type=int, default=None, help="default: as many as fit in --budget-min")
    p.add_argument("--steps", type=int, default=None, help="exact optimizer steps (over --epochs)")
    p.add_argument("--budget-min", type=float, default=25.0, help="minutes, loading included")
    p.add_argument("--batch-size", type=int, default=128)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--lr", type=float, default=None, help="AdamW's learning rate (default: BCConfig's)")
    p.add_argument("--representation", default="", help="WPS, PATH or P+WP (default: the preset's)")
    p.add_argument(
        "--generator", default="", help="single_gru, multi_gru or multi_linear (default: the preset's)"
    )
    _add_model_flags(p)
    p.set_defaults(fn=cmd_train_bc)

    p = sub.add_parser(
        "dagger", help="behaviour cloning, then DAgger rounds: the model drives, the expert labels"
    )
    p.add_argument("--data", required=True, help="the expert dataset (plantrl collect --out)")
    p.add_argument("--out", required=True)
    p.add_argument("--preset", default="cpu", help="tiny, quick, cpu or paper")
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
    _add_model_flags(p)
    p.set_defaults(fn=cmd_dagger)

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
        "--set", action="append", metavar="KEY=VALUE", help="override a FinetuneConfig field, e.g. n_envs=4"
    )
    p.set_defaults(fn=cmd_finetune)

    p = sub.add_parser("probe", help="the paper's perturbation analyses, drivers side by side")
    p.add_argument(
        "name",
        help="a probe name or 'all': obstacle_position, obstacle_distance, clearance, "
        "ego_rotation, cut_in_distance, speed_limit, post_crash, fence",
    )
    p.add_argument("--driver", action="append", help="expert, lane-follower, bc:RUN, ppo:RUN (repeat)")
    p.add_argument("--out", required=True)
    p.add_argument("--seeds", type=int, default=None, help="the first N probe seeds (default all 5)")
    p.set_defaults(fn=cmd_probe)

    p = sub.add_parser("report", help="markdown report from evaluation folders and probe results")
    p.add_argument("runs", nargs="+", help="evaluation folders (plantrl evaluate --out), named by folder")
    p.add_argument("--probes", default="", help="a probe folder (plantrl probe --out)")
    p.add_argument("--out", default="report.md")
    p.add_argument("--baseline", default=None, help="the folder name others are paired against (default bc)")
    p.set_defaults(fn=cmd_report)

    p = sub.add_parser("pipeline", help="collect -> train-bc -> evaluate, resumable stage by stage")
    p.add_argument("--preset", default="quick", help="smoke, quick or cpu")
    p.add_argument("--out", default="out/pipeline")
    p.set_defaults(fn=cmd_pipeline)

    p = sub.add_parser("bench", help="speed benchmarks")
    p.add_argument("what", choices=["world", "ppo"])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--seconds", type=float, default=3.0, help="wall time per measurement (at least one episode)"
    )
    p.add_argument("--episode-ticks", type=int, default=800, help="ticks per timed episode (800 = 40 s)")
    p.add_argument("--preset", default="cpu", help="ppo: PlanT preset")
    p.add_argument("--decisions", type=int, default=2048, help="ppo: env steps of our PPO")
    p.add_argument("--n-envs", type=int, default=2, help="ppo: parallel envs")
    p.add_argument("--vec-env", default="subproc", choices=["subproc", "dummy"])
    p.add_argument("--threads", type=int, default=2, help="ppo: torch threads of the learner")
    p.add_argument(
        "--critic-token", default="value", choices=["value", "plan"], help="ppo: what the critic reads"
    )
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(fn=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args))
    except (ValueError, FileNotFoundError, atomic.FolderBusy) as exc:
        print(f"plantrl {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
