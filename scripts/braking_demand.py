"""How hard drivers make oncoming cars brake: the reading behind the ``forced_braking`` reward term.

For each driver, rotation and train seed of construction_obstacle, one closed-loop episode
with the ego set 15 m before the warning sign and turned as the rotation probe turns it
(``perturb.SWEEPS["ego_rotation"]``; "as packaged" leaves the scene alone), and after every
decision ``rewards.braking_demand``. Printed per driver and rotation: the mean over episodes of
the largest demand (m/s^2), the mean sum over decisions of the demand beyond the tolerated
braking (what the term charges before its weight), the episodes with any charge, and the
collisions. Train seeds only: probe seeds stay for the probes.

    python scripts/braking_demand.py expert bc:docs/results/models/dagger_default_s0.pt
"""

from __future__ import annotations

import argparse

import numpy as np

from plantrl.envs.perturb import IDENTITY, SWEEPS, Perturbation
from plantrl.envs.suites import get_suite
from plantrl.eval.probes import episode
from plantrl.policies.drivers import Driver, make_driver
from plantrl.rl_finetune.rewards import RewardConfig, braking_demand

FAMILY = "construction_obstacle"


def episode_demands(driver: Driver, seed: int, perturbation: Perturbation) -> tuple[np.ndarray, int]:
    """The braking demand after each decision of one episode, and its collisions."""
    _, steps, demands, _ = episode(
        driver, FAMILY, seed, perturbation, on_step=lambda env, plan: braking_demand(env.world)
    )
    return np.array(demands), sum(len(s["collisions"]) for s in steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("drivers", nargs="+", help="driver specs, as plantrl evaluate --driver takes them")
    parser.add_argument("--seeds", type=int, default=12, help="the first N train seeds of short")
    parser.add_argument("--rotations", default="as packaged,0,20,30", help="comma-separated degrees")
    args = parser.parse_args()
    seeds = get_suite("short").seeds("train")[: args.seeds]
    _, variants = SWEEPS["ego_rotation"]
    by_label = {label: v for label, v in variants}
    tolerated = RewardConfig().tolerated_braking
    for rotation in args.rotations.split(","):
        perturbation = IDENTITY if rotation == "as packaged" else by_label[f"{int(rotation)} deg"]
        for spec in args.drivers:
            driver = make_driver(spec)
            peaks, charges, hits = [], [], 0
            for seed in seeds:
                demands, collisions = episode_demands(driver, seed, perturbation)
                peaks.append(demands.max(initial=0.0))
                charges.append(np.maximum(demands - tolerated, 0.0).sum())
                hits += collisions
            charged = sum(c > 0 for c in charges)
            print(
                f"{rotation:>11} | {spec} | largest {np.mean(peaks):.2f} m/s^2 | beyond {tolerated:g}: "
                f"{np.mean(charges):.2f} per episode, {charged}/{len(seeds)} episodes | {hits} collisions",
                flush=True,
            )


if __name__ == "__main__":
    main()
