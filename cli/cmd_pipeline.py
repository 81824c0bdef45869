"""``plantrl pipeline``: every stage on one preset, resumable stage by stage."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from plantrl.pipeline import PIPELINE_PRESETS, run_pipeline


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "pipeline", help="collect -> BC and DAgger -> PPO -> evaluate -> probes -> report, resumable"
    )
    p.add_argument("--preset", default="quick", choices=sorted(PIPELINE_PRESETS), help="the pipeline's size")
    p.add_argument("--out", default="out/pipeline")
    p.set_defaults(fn=cmd_pipeline)


def cmd_pipeline(args: argparse.Namespace) -> int:
    result = run_pipeline(args.preset, Path(args.out))
    print(json.dumps(result["eval"], indent=2))
    print(f"wrote {args.out}/report.md, {args.out}/pipeline.json, {args.out}/eval/*/summary.json")
    return 0
