"""The ``plantrl`` command. Each sub-command parses its arguments, calls one library
function and prints where its results went; one module per group of sub-commands."""

from __future__ import annotations

import argparse
import sys

from plantrl import atomic
from plantrl.cli import cmd_bench, cmd_eval, cmd_il, cmd_pipeline, cmd_rl, cmd_world

GROUPS = (cmd_world, cmd_il, cmd_rl, cmd_eval, cmd_pipeline, cmd_bench)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="plantrl", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for group in GROUPS:
        group.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args))
    except (ValueError, FileNotFoundError, atomic.FolderBusy) as exc:
        print(f"plantrl {args.command}: error: {exc}", file=sys.stderr)
        return 2
