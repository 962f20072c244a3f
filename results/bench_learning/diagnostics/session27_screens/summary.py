"""Prints, per screen, task and seed, the final deterministic returns of `DMC_NPG` (session 27:
sb3's critic settings, `session26_critic/`), of each screened change on top of it and of
sb3-contrib TRPO's defaults, with means, ratios to TRPO and the paired difference to `DMC_NPG`.

Screens (directories beside this file, each with `npg/<task>_<seed>/`): `step04`,
`--config.normalized_step_size=0.04` (twice TRPO's KL limit); `logstd`,
`--config.init_log_std=-0.5` (a policy std of 0.61 at the start instead of 1); `combo`,
both.
Usage: python summary.py (run from anywhere). Later sessions' screens call `main` on their
own directory."""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
DIAGNOSTICS = os.path.dirname(HERE)
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(DIAGNOSTICS))))  # Repository root.
sys.path.insert(0, os.path.join(DIAGNOSTICS, "session26_critic"))
from bench.learning import npg_curve, trpo_curve  # noqa: E402
from summary import TRPO, find, print_comparison  # noqa: E402  (session 26's)

TASKS = ("cheetah-run", "walker-walk", "cartpole-swingup")


def main(here: str = HERE):
    """Prints every screen in ``here`` (its subdirectories with an ``npg/``)."""
    for screen in sorted(d for d in os.listdir(here) if os.path.isdir(os.path.join(here, d, "npg"))):
        for task in TASKS:
            rows = []
            for seed in range(20):
                new = os.path.join(here, screen, "npg", f"{task}_{seed}")
                base = os.path.join(DIAGNOSTICS, "session26_critic", "npg", f"{task}_{seed}")
                trpo_path = find(TRPO, task, seed)
                if not (os.path.isdir(new) and os.path.isdir(base) and trpo_path):
                    continue
                rows.append((seed, trpo_curve(trpo_path)[-1][1], npg_curve(base)[-1][1], npg_curve(new)[-1][1]))
            if not rows:
                continue
            print_comparison(f"{screen}, {task}", rows, "DMC_NPG", screen)

if __name__ == "__main__":
    main()
