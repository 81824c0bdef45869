"""``plantrl report``: one markdown page from evaluation folders and probe results.

Inputs: evaluation folders (``plantrl evaluate --out``: ``summary.json`` + ``routes.jsonl``),
named by their folder (``expert``, ``lane-follower``, ``bc``, ``ppo`` in a pipeline), and a
probe folder (``plantrl probe --out``). The page holds:

- per suite and split the folders record (one section each; folders of several suites give
  several), the table per driver (DS, RC, IS, NDS, SR, collisions per km by class,
  collisions into standing vehicles, post-crash distance) and the paired DS difference of
  every driver against the baseline of that section (the IL policy, ``bc``, when present)
  with its 95 % bootstrap interval;
- DS per family, drivers side by side, and the line each keeps (``line_offset_m``);
- the probes: question, headline definition, the headline per driver, the plot and frames,
  and a verdict per insight stated from the numbers: does the IL policy show the paper's
  shortcut here, and what did fine-tuning change.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable
from pathlib import Path
from statistics import fmean
from typing import Any

from plantrl import atomic
from plantrl.eval.closed_loop import read_routes
from plantrl.eval.metrics import paired_bootstrap
from plantrl.eval.probes import PROBES, judge, reading_of, short_name

REFERENCE = ("expert", "lane-follower")


def _fmt(v: Any, digits: int = 2) -> str:
    if v is None:
        return "none"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


TABLE_HEAD = (
    "| driver | routes | DS | RC | IS | NDS | SR % | coll/km veh | ped | static "
    "| into standing vehicles | post-crash m | DS - {base} [95 % CI] |",
    "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
)


def _row(name: str, s: dict[str, Any], paired: str) -> str:
    c = s["collisions_per_km"]
    # .get: evaluations written before the count existed show "-", as their results.md does
    standing = s.get("into_standing_vehicles")
    return (
        f"| {name} | {s['routes']} | {s['ds']:.1f} | {s['rc']:.1f} | {s['is']:.3f} | {s['nds']:.1f} | "
        f"{s['success_rate']:.1f} | {c['vehicle']:.2f} | {c['pedestrian']:.2f} | {c['static']:.2f} | "
        f"{'-' if standing is None else standing} | {s['post_crash_m']:.2f} | {paired} |"
    )


def _paired(a: dict[tuple[str, int], float], b: dict[tuple[str, int], float]) -> str:
    if len(set(a) & set(b)) < 2:
        return "-"
    p = paired_bootstrap(a, b)
    return f"{p['mean_diff']:+.1f} [{p['ci_low']:+.1f}, {p['ci_high']:+.1f}] ({p['pairs']} routes)"


def _read_summary(eval_dir: Path) -> dict[str, Any]:
    path = Path(eval_dir) / "summary.json"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no evaluation there (run plantrl evaluate --out {eval_dir})")
    return json.loads(path.read_text())


def by_suite(eval_dirs: list[Path]) -> dict[str, dict[Path, dict[str, Any]]]:
    """Evaluation folders and their summaries, grouped by the ``suite/split`` the summaries
    record, in the order given: routes are paired only within one group."""
    groups: dict[str, dict[Path, dict[str, Any]]] = {}
    for d in map(Path, eval_dirs):
        s = _read_summary(d)
        key = f"{s.get('suite', '?')}/{s.get('split', '?')}"
        group = groups.setdefault(key, {})
        if any(d.name == o.name for o in group):
            raise ValueError(f"{d}: two {key} evaluation folders are named {d.name!r}; rename one")
        group[d] = s
    return groups


def suite_section(group: dict[Path, dict[str, Any]], baseline: str | None) -> list[str]:
    """The suite table per driver, then one per family, each with paired DS intervals
    (folders of one suite and split, with their summaries: ``by_suite``)."""
    summaries, route_ds = {}, {}
    for d, summary in group.items():
        summaries[d.name] = summary
        route_ds[d.name] = {(r["scenario"], r["seed"]): r for r in read_routes(d / "routes.jsonl")}
    names = list(summaries)
    base = baseline or ("bc" if "bc" in names else names[0])
    if base not in names:
        raise ValueError(f"--baseline {base!r} is none of {names} ({[str(d) for d in group]})")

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
    lines += seeds_table(summaries, ds_of)
    lines += _line_table(summaries, families)
    lines += ["", "### Per family", ""]
    for f in families:
        lines += [f"**{f}**", "", TABLE_HEAD[0].format(base=base), TABLE_HEAD[1]]
        for name, s in summaries.items():
            if f in s["per_family"]:
                paired = "baseline" if name == base else _paired(ds_of(name, f), ds_of(base, f))
                lines.append(_row(name, s["per_family"][f], paired))
        lines.append("")
    return lines


# folders of several IL seeds: bc-s0, ppo-s0, ppo-nomap-s0, bc-s1, ...
SEEDED_NAME = re.compile(r"^(bc|ppo|ppo-nomap)-s(\d+)$")


def seeds_table(
    summaries: dict[str, dict[str, Any]], ds_of: Callable[[str], dict[tuple[str, int], float]]
) -> list[str]:
    """Where the folders are named per IL seed (``bc-sK``, ``ppo-sK``, ``ppo-nomap-sK``), each
    RL model against the IL of its own seed: DS with its paired interval, RC, collisions per km
    and post-crash driving as shares of the IL's; then the mean over seeds of each. Nothing
    when no folder is so named."""
    seeded: dict[str, dict[str, str]] = {}
    for name in summaries:
        match = SEEDED_NAME.match(name)
        if match:
            seeded.setdefault(match[2], {})[match[1]] = name
    pairs = [
        (seed, roles) for seed, roles in sorted(seeded.items(), key=lambda kv: int(kv[0])) if "bc" in roles
    ]
    if not pairs:
        return []
    lines = [
        "",
        "Each RL model against the IL model of its own seed (collisions per km and post-crash "
        "driving as shares of that IL's):",
        "",
        "| IL seed | driver | DS | DS - IL [95 % CI] | RC - IL | collisions/km | share of IL's "
        "| post-crash m | share of IL's |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    # per RL role: DS - IL, RC - IL, and the two shares of IL's (None where IL's is 0)
    gathered: dict[str, list[tuple[float, float, float | None, float | None]]] = {}
    for seed, roles in pairs:
        il = summaries[roles["bc"]]
        il_ds, il_coll, il_post = ds_of(roles["bc"]), il["collisions_per_km"]["all"], il["post_crash_m"]
        lines.append(f"| {seed} | {roles['bc']} | {il['ds']:.1f} | | | {il_coll:.3f} | | {il_post:.1f} | |")
        for role in ("ppo", "ppo-nomap"):
            if role not in roles:
                continue
            rl = summaries[roles[role]]
            rl_coll, rl_post = rl["collisions_per_km"]["all"], rl["post_crash_m"]
            coll_share = rl_coll / il_coll if il_coll > 0 else None
            post_share = rl_post / il_post if il_post > 0 else None
            gathered.setdefault(role, []).append(
                (rl["ds"] - il["ds"], rl["rc"] - il["rc"], coll_share, post_share)
            )
            lines.append(
                f"| {seed} | {roles[role]} | {rl['ds']:.1f} | {_paired(ds_of(roles[role]), il_ds)} | "
                f"{rl['rc'] - il['rc']:+.1f} | {rl_coll:.3f} | {_pct(coll_share)} | {rl_post:.1f} | "
                f"{_pct(post_share)} |"
            )
    for role, rows in gathered.items():
        ds, rc, coll, post = ([v for v in column if v is not None] for column in zip(*rows, strict=True))
        lines.append(
            f"| mean of {len(rows)} | {role} | | {fmean(ds):+.1f} | {fmean(rc):+.1f} | | "
            f"{_pct(fmean(coll) if coll else None)} | | {_pct(fmean(post) if post else None)} |"
        )
    return lines


def _pct(share: float | None) -> str:
    return "-" if share is None else f"{100 * share:.0f} %"


def _line_table(summaries: dict[str, dict[str, Any]], families: list[str]) -> list[str]:
    """The line each driver keeps per family (``line_offset_m``); nothing for folders that
    did not record it."""

    def signed(line: float | None) -> str:
        return "-" if line is None else f"{line:+.2f}"

    rows = [
        [signed(s["per_family"].get(f, {}).get("line_offset_m")) for s in summaries.values()]
        for f in families
    ]
    if all(c == "-" for row in rows for c in row):
        return []
    overall = [signed(s.get("line_offset_m")) for s in summaries.values()]
    lines = [
        "",
        "Line kept per family: the median offset from the route's centreline over a route, m, "
        "left positive, averaged over the family's routes (a fine-tuning that moves every "
        "family's line one way has learned a bias, not a scene):",
        "",
        "| family | " + " | ".join(summaries) + " |",
        "| --- |" + " --- |" * len(summaries),
    ]
    lines.append("| all routes | " + " | ".join(overall) + " |")
    return lines + [f"| {f} | " + " | ".join(row) + " |" for f, row in zip(families, rows, strict=True)]


def _driver_role(spec: str) -> str:
    if spec in REFERENCE:
        return spec
    return spec.split(":")[0] if ":" in spec else spec


def _specs_by_role(headline: dict[str, Any]) -> dict[str, list[str]]:
    """A probe's driver specs grouped by role (``bc``, ``ppo``, ...), in the order named."""
    specs: dict[str, list[str]] = {}
    for spec in headline:
        specs.setdefault(_driver_role(spec), []).append(spec)
    return specs


def verdict(probe: dict[str, Any]) -> str:
    """A sentence per insight from the readings, judged by the probe's rule
    (``eval/probes.py``) against the ``expert``. With several IL drivers (IL seeds) the k-th
    ``bc:`` driver is paired with the k-th ``ppo:`` and ``ppo-nomap:`` driver, as
    ``plantrl probe`` lists them seed by seed, and each pair gets its own sentence (a markdown
    list after a blank line)."""
    specs = _specs_by_role(probe["headline"])
    ils = specs.get("bc", [])
    if not ils:
        return "no IL result"
    expert = reading_of(probe, "expert")

    def kth(role: str, k: int) -> dict[str, Any] | None:
        found = specs.get(role, [])
        return reading_of(probe, found[k]) if k < len(found) else None

    pairs = []
    for k, il_spec in enumerate(ils):
        il = reading_of(probe, il_spec)
        assert il is not None  # il_spec is a key of the headline
        pairs.append(_pair_verdict(probe, il, kth("ppo", k), kth("ppo-nomap", k), expert))
    if len(pairs) == 1:
        return pairs[0]
    return "\n".join(
        ["", ""] + [f"- *{short_name(il)}*: {said}" for il, said in zip(ils, pairs, strict=True)]
    )


def _pair_verdict(
    probe: dict[str, Any],
    il: dict[str, Any],
    rl: dict[str, Any] | None,
    nomap: dict[str, Any] | None,
    expert: dict[str, Any] | None,
) -> str:
    """The sentence for one IL reading, its RL reading and that model at identity."""
    spec = PROBES[probe["probe"]]
    numbers = f"IL: {_fmt(il['headline'])}, expert: {_fmt(expert['headline'] if expert else None)}"
    if rl is not None:
        numbers += f", RL: {_fmt(rl['headline'])}"
    parts = [f"{numbers} ({probe['unit']})."]
    il_state, il_why = judge(spec, il, expert)
    if il_state == "inconclusive":
        parts.append(f"Inconclusive for the IL policy: {il_why}.")
    elif il_state == "shortcut":
        parts.append(f"Reproduces: {spec.rule.statement}.")
    else:
        parts.append(f"Does not reproduce for the IL policy here ({il_why}).")
    if rl is not None:
        rl_state, rl_why = judge(spec, rl, expert)
        change = {
            ("shortcut", "absent"): "Fine-tuning removed it.",
            ("absent", "shortcut"): "Fine-tuning introduced it.",
            ("shortcut", "shortcut"): "Fine-tuning did not remove it.",
            ("absent", "absent"): "Fine-tuning kept it absent.",
        }.get((il_state, rl_state))
        if change is None:  # one of the two is inconclusive
            change = f"The RL policy {_shows(rl_state, rl_why)}."
        parts.append(change)
    if nomap is not None:
        says = _shows(*judge(spec, nomap, expert))
        parts.append(f"With its crash map at identity ({_fmt(nomap['headline'])}) the RL policy {says}.")
    return " ".join(parts)


def _shows(state: str, why: str) -> str:
    return {"shortcut": "shows it", "absent": "does not show it"}.get(state, f"is inconclusive ({why})")


OVERVIEW_ROLES = (("bc", "IL"), ("ppo", "RL"), ("ppo-nomap", "RL, crash map at identity"))


def _mean_gap(values: list[float], reference: float) -> float:
    return sum(abs(v - reference) for v in values) / len(values)


def probe_overview(results: dict[str, dict[str, Any]]) -> list[str]:
    """One row per probe over every driver of each role (several IL seeds, their RL models):
    the mean headline with its range (max - min), whether the probe is open (the IL mean
    differs from the reference by more than the IL range) and whether RL comes closer to the
    reference (mean |RL - reference| below mean |IL - reference| by more than the IL range).
    The reference is the expert's headline, or the rule's ``target`` where the expert has the
    shortcut itself."""
    labels = " | ".join(f"{label} mean (range)" for _, label in OVERVIEW_ROLES)
    lines = [
        f"| probe | insight | reference | {labels} | open | RL closer to the reference "
        "| RL closer, map at identity |",
        "| --- " * (3 + len(OVERVIEW_ROLES) + 3) + "|",
    ]
    for name, probe in results.items():
        target = PROBES[name].rule.target
        reference = target if target is not None else probe["headline"].get("expert")
        headline = probe["headline"]
        by_role = {
            role: [float(headline[s]) for s in specs if headline[s] is not None]
            for role, specs in _specs_by_role(headline).items()
        }
        cells = []
        for role, _ in OVERVIEW_ROLES:
            v = by_role.get(role, [])
            cells.append(f"{_fmt(sum(v) / len(v))} ({_fmt(max(v) - min(v))})" if v else "-")
        il = by_role.get("bc", [])
        flags = ["-", "-", "-"]
        if il and reference is not None:
            spread = max(il) - min(il)
            flags[0] = "yes" if abs(sum(il) / len(il) - reference) > spread else "no"
            for k, role in enumerate(("ppo", "ppo-nomap"), start=1):
                if by_role.get(role):
                    nearer = _mean_gap(by_role[role], reference) < _mean_gap(il, reference) - spread
                    flags[k] = "yes" if nearer else "no"
        source = "target" if target is not None else "expert"
        lines.append(
            f"| {name} | {probe['insight']} | {_fmt(reference)} ({source}) | "
            + " | ".join(cells + flags)
            + " |"
        )
    return lines


def probes_section(probe_dir: Path, out_dir: Path) -> list[str]:
    lines = ["## Probes: the paper's analyses", ""]
    found = {
        name: json.loads((Path(probe_dir) / name / "probe.json").read_text())
        for name in PROBES
        if (Path(probe_dir) / name / "probe.json").exists()
    }
    if found:
        lines += probe_overview(found) + [""]
    for name in PROBES:
        if name not in found:
            lines += [f"### {name}", "", f"not run (no {Path(probe_dir) / name / 'probe.json'})", ""]
            continue
        probe = found[name]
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
        try:
            said = verdict(probe)
        except KeyError as missing:  # a rule reads a detail this probe.json predates
            raise ValueError(
                f"{Path(probe_dir) / name / 'probe.json'}: no detail {missing.args[0]!r}, which the "
                f"verdict of {name} reads; it was written by an older plantrl: rerun `plantrl probe {name}`"
            ) from None
        lines += ["", f"**Verdict.** {said}", "", f"![{name}]({rel}/plot.png)", ""]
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
    for group in by_suite(eval_dirs).values():
        lines += suite_section(group, baseline)
    if probe_dir is not None:
        lines += probes_section(probe_dir, out.parent)
    return atomic.write_text(out, "\n".join(lines) + "\n")
