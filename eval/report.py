"""``plantrl report``: one markdown page from evaluation folders and probe results.

Inputs: evaluation folders (``plantrl evaluate --out``: ``summary.json`` + ``routes.jsonl``),
named by their folder (``expert``, ``lane-follower``, ``bc``, ``ppo`` in a pipeline), and a
probe folder (``plantrl probe --out``). The page holds:

- the suite table per driver (DS, RC, IS, NDS, SR, collisions per km by class, post-crash
  distance) and the paired DS difference of every driver against the baseline (the IL
  policy, ``bc``, when present) with its 95 % bootstrap interval;
- DS per family, drivers side by side;
- the probes: question, headline definition, the headline per driver, the plot and frames,
  and a verdict per insight stated from the numbers: does the IL policy show the paper's
  shortcut here, and what did fine-tuning change.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from plantrl import atomic
from plantrl.eval.closed_loop import read_routes
from plantrl.eval.metrics import paired_bootstrap
from plantrl.eval.probes import PROBES

REFERENCE = ("expert", "lane-follower")


def _fmt(v: Any, digits: int = 2) -> str:
    if v is None:
        return "none"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


TABLE_HEAD = (
    "| driver | routes | DS | RC | IS | NDS | SR % | coll/km veh | ped | static | post-crash m "
    "| DS - {base} [95 % CI] |",
    "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
)


def _row(name: str, s: dict[str, Any], paired: str) -> str:
    c = s["collisions_per_km"]
    return (
        f"| {name} | {s['routes']} | {s['ds']:.1f} | {s['rc']:.1f} | {s['is']:.3f} | {s['nds']:.1f} | "
        f"{s['success_rate']:.1f} | {c['vehicle']:.2f} | {c['pedestrian']:.2f} | {c['static']:.2f} | "
        f"{s['post_crash_m']:.2f} | {paired} |"
    )


def _paired(a: dict[tuple[str, int], float], b: dict[tuple[str, int], float]) -> str:
    if len(set(a) & set(b)) < 2:
        return "-"
    p = paired_bootstrap(a, b)
    return f"{p['mean_diff']:+.1f} [{p['ci_low']:+.1f}, {p['ci_high']:+.1f}] ({p['pairs']} routes)"


def suite_section(eval_dirs: list[Path], baseline: str | None) -> list[str]:
    """The suite table per driver, then one per family, each with paired DS intervals."""
    summaries, route_ds = {}, {}
    for d in eval_dirs:
        path = Path(d) / "summary.json"
        if not path.exists():
            raise FileNotFoundError(f"{path}: no evaluation there (run plantrl evaluate --out {d})")
        name = Path(d).name
        summaries[name] = json.loads(path.read_text())
        route_ds[name] = {(r["scenario"], r["seed"]): r for r in read_routes(Path(d) / "routes.jsonl")}
    names = list(summaries)
    base = baseline or ("bc" if "bc" in names else names[0])
    if base not in names:
        raise ValueError(f"--baseline {base!r} is none of {names}")

    def ds_of(name: str, family: str | None = None) -> dict[tuple[str, int], float]:
        return {k: float(r["ds"]) for k, r in route_ds[name].items() if family in (None, r["family"])}

    first = next(iter(summaries.values()))
    lines = [f"## Closed loop: {first.get('suite', '?')}/{first.get('split', '?')}", ""]
    lines += [TABLE_HEAD[0].format(base=base), TABLE_HEAD[1]]
    for name, s in summaries.items():
        lines.append(_row(name, s, "baseline" if name == base else _paired(ds_of(name), ds_of(base))))
    families = sorted({f for s in summaries.values() for f in s["per_family"]})
    lines += ["", "DS per family:", "", "| family | " + " | ".join(names) + " |"]
    lines.append("| --- |" + " --- |" * len(names))
    for f in families:
        cells = [
            _fmt(s["per_family"][f]["ds"], 1) if f in s["per_family"] else "-" for s in summaries.values()
        ]
        lines.append(f"| {f} | " + " | ".join(cells) + " |")
    lines += ["", "### Per family", ""]
    for f in families:
        lines += [f"**{f}**", "", TABLE_HEAD[0].format(base=base), TABLE_HEAD[1]]
        for name, s in summaries.items():
            if f in s["per_family"]:
                paired = "baseline" if name == base else _paired(ds_of(name, f), ds_of(base, f))
                lines.append(_row(name, s["per_family"][f], paired))
        lines.append("")
    return lines


def _driver_role(spec: str) -> str:
    if spec in REFERENCE:
        return spec
    return spec.split(":")[0] if ":" in spec else spec


def verdict(probe: dict[str, Any]) -> str:
    """A sentence per insight from the headline numbers (IL = the ``bc:`` driver, RL = ``ppo:``)."""
    by_role = {_driver_role(k): v for k, v in probe["headline"].items()}
    il, rl, expert = by_role.get("bc"), by_role.get("ppo"), by_role.get("expert")
    name = probe["probe"]
    if il is None and name not in ("ego_rotation", "cut_in_distance"):
        return "no IL result"
    rules = {
        "obstacle_position": (
            lambda v: v is not None and abs(v) > 0.5,
            "the path still swerves where the lane is clear",
        ),
        "obstacle_distance": (
            lambda v: v is not None and expert is not None and v < expert - 20,
            "the path fails to clear the obstacle more often than the expert's",
        ),
        "clearance": (
            lambda v: v is not None and expert is not None and v < expert - 0.3,
            "it passes the obstacle closer than the expert",
        ),
        "ego_rotation": (
            lambda v: v is not None and v > 0,
            "rotating the ego makes it speed up (rotation read as 'road clear')",
        ),
        "cut_in_distance": (lambda v: v is not None, "it keeps speed with the car already in its corridor"),
        "speed_limit": (
            lambda v: v is not None and v > (expert or 0.0),
            "it hits the pedestrian at 120 km/h more often than the expert",
        ),
        "post_crash": (lambda v: v is not None and v > 5.0, "it drives on after the collision"),
        "fence": (lambda v: v is not None and v > (expert or 0.0), "it hits the fence it cannot see"),
    }
    shortcut, text = rules[name]
    details = {_driver_role(k): v for k, v in probe.get("details", {}).items()}
    il_details = details.get("bc", {})
    # where the IL policy does nothing at all, the probe cannot show the shortcut
    if name == "obstacle_position" and abs(il_details.get("as_built_offset_m") or 0.0) < 1.0:
        return (
            f"IL: {_fmt(il)} m, expert: {_fmt(expert)} m. Inconclusive: the IL path does not move "
            f"around the site even as built (offset {_fmt(il_details.get('as_built_offset_m'))} m), "
            "so it ignores the obstacle everywhere rather than where it is."
        )
    if name == "ego_rotation" and il == 0:
        return (
            f"IL: {_fmt(il)} deg. Inconclusive: the IL policy is already fast unrotated "
            f"({_fmt(il_details.get('speed_at_0_deg'))} m/s predicted), so there is no waiting for "
            "a rotation to break."
        )
    parts = [
        f"IL: {_fmt(il)}, expert: {_fmt(expert)}"
        + (f", RL: {_fmt(rl)}" if "ppo" in by_role else "")
        + f" ({probe['unit']})."
    ]
    parts.append(
        "Reproduces: " + text + "." if shortcut(il) else "Does not reproduce for the IL policy here."
    )
    if "ppo" in by_role:
        if shortcut(il) and not shortcut(rl):
            parts.append("Fine-tuning removed it.")
        elif shortcut(rl) and not shortcut(il):
            parts.append("Fine-tuning introduced it.")
        elif shortcut(il):
            parts.append("Fine-tuning did not remove it.")
        else:
            parts.append("Fine-tuning kept it absent.")
    return " ".join(parts)


def probes_section(probe_dir: Path, out_dir: Path) -> list[str]:
    lines = ["## Probes: the paper's analyses", ""]
    for name in PROBES:
        path = Path(probe_dir) / name / "probe.json"
        if not path.exists():
            lines += [f"### {name}", "", f"not run (no {path})", ""]
            continue
        probe = json.loads(path.read_text())
        rel = os.path.relpath(Path(probe_dir) / name, out_dir)
        lines += [
            f"### Insight {probe['insight']}: {name} ({probe['mode']})",
            "",
            probe["question"],
            "",
            f"Headline: {probe['headline_definition']}.",
            "",
            "| driver | headline |",
            "| --- | --- |",
        ]
        lines += [f"| {k} | {_fmt(v)} |" for k, v in probe["headline"].items()]
        lines += ["", f"**Verdict.** {verdict(probe)}", "", f"![{name}]({rel}/plot.png)", ""]
        frames = sorted((Path(probe_dir) / name / "frames").glob("*.png"))
        if frames:
            lines.append(" ".join(f"![frame]({rel}/frames/{f.name})" for f in frames[:6]))
            lines.append("")
    return lines


def write_report(
    eval_dirs: list[Path], probe_dir: Path | None, out: Path, baseline: str | None = None, preamble: str = ""
) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    lines = ["# plantrl report: expert, IL and RL side by side", ""]
    if preamble:
        lines += [preamble, ""]
    lines += suite_section(eval_dirs, baseline)
    if probe_dir is not None:
        lines += probes_section(probe_dir, out.parent)
    return atomic.write_text(out, "\n".join(lines) + "\n")
