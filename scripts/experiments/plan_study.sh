#!/usr/bin/env bash
# The paper's 3 x 3 study (plan representation x generator) at a small budget: each
# combination trains the `quick` preset on the same data and is scored on the short/val
# split (66 routes). One seed each. Either each gets BUDGET minutes (the default), or, with
# STEPS, each makes exactly that many optimizer steps: the same samples for all, as in the
# paper.
# Usage: bash scripts/experiments/plan_study.sh DATA_DIR OUT_DIR [BUDGET_MIN] [STEPS]
set -euo pipefail
DATA=$1
OUT=$2
BUDGET=${3:-2}
LENGTH=(--budget-min "$BUDGET")
if [ -n "${4:-}" ]; then LENGTH=(--steps "$4"); fi
mkdir -p "$OUT"
for rep in WPS PATH P+WP; do
  for gen in single_gru multi_gru multi_linear; do
    run="$OUT/${rep//+/_}__$gen"
    # the log keeps tqdm's last lines and the training's wall time (`time`'s "real")
    ( time plantrl train-bc --data "$DATA" --out "$run" --preset quick "${LENGTH[@]}" \
      --representation "$rep" --generator "$gen" ) 2>&1 | tr '\r' '\n' | tail -5 > "$run.train.log"
    plantrl evaluate --driver "bc:$run" --split val --out "$run/eval_val"
  done
done
python - "$OUT" <<'PY'
import json, re, sys
from pathlib import Path
from plantrl.eval.metrics import paired_bootstrap
from plantrl.policies import checkpoint
root = Path(sys.argv[1])
fmt = lambda v: "-" if v is None else f"{v:.3f}"
print("| representation | generator | epochs | train time | val waypoint L1 m | val path L1 m | val DS [95 % CI] | val SR % |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
for run in sorted(p for p in root.iterdir() if (p / "eval_val" / "summary.json").exists()):
    rep, gen = run.name.split("__")
    cfg = json.loads((run / "config.json").read_text())
    s = json.loads((run / "eval_val" / "summary.json").read_text())
    # the noise of one evaluation: a bootstrap over the routes (the DS against 0)
    routes = [json.loads(line) for line in (run / "eval_val" / "routes.jsonl").read_text().splitlines()]
    ds = {(r["scenario"], r["seed"]): r["ds"] for r in routes}
    ci = paired_bootstrap(ds, dict.fromkeys(ds, 0.0))
    _, meta = checkpoint.load(run / "model.pt")
    val = meta.get("val", {})
    log = run.with_name(run.name + ".train.log")
    real = re.search(r"real\s+(\S+)", log.read_text()) if log.exists() else None
    took = real.group(1) if real else "-"
    print(
        f"| {rep.replace('_', '+')} | {gen} | {cfg['epochs']:.1f} | {took} | {fmt(val.get('waypoints_l1'))} "
        f"| {fmt(val.get('path_l1'))} | {s['ds']:.1f} [{ci['ci_low']:.1f}, {ci['ci_high']:.1f}] "
        f"| {s['success_rate']:.1f} |"
    )
PY
