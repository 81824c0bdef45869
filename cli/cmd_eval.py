"""``plantrl evaluate``, ``trace``, ``probe`` and ``report``: closed-loop scoring, one
episode decision by decision, the paper's probes, and the IL-vs-RL report."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from plantrl.cli.args import add_backend
from plantrl.envs.suites import USER_BASE, scenario_suite
from plantrl.eval.closed_loop import compare, evaluate
from plantrl.eval.probes import PROBES, run_probes
from plantrl.eval.report import write_report
from plantrl.eval.trace import summary_line, table, trace_route, write_csv

DRIVERS = "expert, lane-follower, bc:RUN, ppo:RUN or ppo-nomap:RUN (its crash map at identity)"


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("evaluate", help="closed-loop benchmark of a driver over a suite")
    p.add_argument("--driver", default="expert", help=f"{DRIVERS} (default expert)")
    p.add_argument("--suite", default="short", help="a packaged suite (short, long) or a suite file (.yaml)")
    p.add_argument("--split", default="test")
    p.add_argument(
        "--scenarios",
        nargs="+",
        metavar="PATH",
        help="score these scenario files or folders of them instead of a suite (with --seeds)",
    )
    p.add_argument(
        "--seeds",
        type=int,
        default=5,
        help=f"with --scenarios: seeds per scenario, from {USER_BASE} (no packaged split uses them)",
    )
    p.add_argument("--out", default="", help="the result folder (default out/eval/<driver>)")
    p.add_argument("--workers", type=int, default=2, help="worker processes")
    p.add_argument("--limit", type=int, default=None, help="only the first N routes (smoke runs)")
    p.add_argument(
        "--compare", nargs=2, metavar=("A", "B"), help="paired DS comparison of two result folders"
    )
    add_backend(p)
    p.set_defaults(fn=cmd_evaluate)

    p = sub.add_parser("trace", help="one episode of one driver, decision by decision")
    p.add_argument("scenario", help="a scenario file or packaged family, e.g. invading_turn")
    p.add_argument("--driver", required=True, help=DRIVERS)
    p.add_argument("--seed", type=int, default=300_000, help="the route's seed (test seeds start at 300000)")
    p.add_argument("--every", type=int, default=4, help="print every N-th decision (collisions always)")
    p.add_argument("--csv", default="", help="also write every decision to this CSV file")
    p.set_defaults(fn=cmd_trace)

    p = sub.add_parser("probe", help="the paper's perturbation analyses, drivers side by side")
    p.add_argument("name", help=f"a probe name or 'all': {', '.join(PROBES)}")
    p.add_argument("--driver", action="append", help=f"{DRIVERS} (repeat)")
    p.add_argument("--out", required=True)
    p.add_argument("--seeds", type=int, default=None, help="the first N probe seeds (default all)")
    p.add_argument("--suite", default="short", help="whose probe seeds: a packaged suite or a suite file")
    p.add_argument("--workers", type=int, default=2, help="worker processes, one (driver, seed) each")
    p.add_argument(
        "--rerun",
        action="store_true",
        help="run every probe again (by default one whose probe.json has these drivers and seeds is kept)",
    )
    add_backend(p, "where the (driver, seed) jobs run")
    p.set_defaults(fn=cmd_probe)

    p = sub.add_parser("report", help="markdown report from evaluation folders and probe results")
    p.add_argument("runs", nargs="+", help="evaluation folders (plantrl evaluate --out), named by folder")
    p.add_argument("--probes", default="", help="a probe folder (plantrl probe --out)")
    p.add_argument("--out", default="report.md")
    p.add_argument("--baseline", default=None, help="the folder name others are paired against (default bc)")
    p.add_argument("--preamble", default="", help="text under the title: what the drivers are")
    p.set_defaults(fn=cmd_report)


def cmd_evaluate(args: argparse.Namespace) -> int:
    if args.compare:
        print(json.dumps(compare(Path(args.compare[0]), Path(args.compare[1])), indent=2))
        return 0
    out = Path(args.out) if args.out else Path("out/eval") / re.sub(r"[^\w.-]+", "_", args.driver)
    suite = scenario_suite(args.scenarios, args.seeds, args.split) if args.scenarios else args.suite
    summary = evaluate(
        args.driver, suite, args.split, out, workers=args.workers, limit=args.limit, backend=args.backend
    )
    keys = ("ds", "rc", "is", "nds", "success_rate", "post_crash_m", "min_speed_factor")
    print(
        json.dumps(
            {k: round(summary[k], 3) for k in keys} | {"collisions_per_km": summary["collisions_per_km"]}
        )
    )
    print(f"wrote {out}/summary.json, {out}/results.md, {out}/routes.jsonl")
    return 0


def cmd_trace(args: argparse.Namespace) -> int:
    if args.every < 1:
        raise SystemExit(f"plantrl trace: --every must be >= 1, got {args.every}")
    rows = trace_route(args.driver, args.scenario, args.seed)
    print(table(rows, every=args.every))
    print(summary_line(rows))
    if args.csv:
        write_csv(rows, Path(args.csv))
        print(f"wrote {args.csv}")
    return 0


def cmd_probe(args: argparse.Namespace) -> int:
    if not args.driver:
        raise SystemExit("plantrl probe NAME: give at least one --driver")
    names = list(PROBES) if args.name == "all" else [args.name]
    run_probes(
        names,
        args.driver,
        Path(args.out),
        seeds=args.seeds,
        suite=args.suite,
        workers=args.workers,
        backend=args.backend,
        rerun=args.rerun,
    )
    print(f"wrote {args.out}/<probe>/rows.csv, plot.png, probe.json, frames/")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    path = write_report(
        [Path(d) for d in args.runs],
        Path(args.probes) if args.probes else None,
        Path(args.out),
        args.baseline,
        args.preamble,
    )
    print(f"wrote {path}")
    return 0
