"""Average the weights of PlanT checkpoints that share one model config (a "model soup").

    python scripts/experiments/average_checkpoints.py OUT.pt RUN_OR_CKPT [RUN_OR_CKPT ...]

Meant for PPO runs fine-tuned from one starting model: they move its weights by about 0.1 %
(docs/ppo.md, `param_drift.json`), so their mean is a model near all of them. The crash
map's two numbers are averaged as they are stored (log-gain and offset). The result is a
PlanT checkpoint that drives with `plantrl evaluate --driver ppo:OUT.pt`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from plantrl.policies import checkpoint


def main(argv: list[str]) -> int:
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    out, sources = Path(argv[0]), [checkpoint.resolve(Path(a)) for a in argv[1:]]
    checkpoint.save_average(out, sources)
    print(f"{out}: mean of {len(sources)} checkpoints")
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main(sys.argv[1:]))
    except (checkpoint.CheckpointError, FileNotFoundError, ValueError) as exc:
        raise SystemExit(f"average_checkpoints: {exc}") from None
