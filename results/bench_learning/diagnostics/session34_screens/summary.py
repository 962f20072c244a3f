"""Prints session 34's screens against the `DMC_NPG` before them (session 27's, kept in
`../session26_critic/npg/`) and sb3-contrib TRPO's defaults on the same seeds, the screens on
top of `obsnorm` also against `obsnorm`, and draws `curves.png` (`obsnorm`, `DMC_NPG` from
session 34 on, against TRPO: mean and one standard deviation over the seeds).

Screens (directories beside this file, each with `npg/<task>_<seed>/`): `obsnorm`,
`--config.normalize_observations=true` (running standardisation of the policy's and the value
function's inputs, Brax's option); `obsnorm_step04`, that and
`--config.normalized_step_size=0.04`; `obsnorm_logstd`, that and `--config.init_log_std=-0.5`.
Usage: python summary.py (run from anywhere)."""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
DIAGNOSTICS = os.path.dirname(HERE)
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(DIAGNOSTICS))))  # Repository root.
sys.path.insert(0, os.path.join(DIAGNOSTICS, "session26_critic"))
from bench.learning import npg_curve, plot, trpo_curve  # noqa: E402
from summary import TRPO, find, print_comparison  # noqa: E402  (session 26's)

TASKS = ("cheetah-run", "walker-walk", "cartpole-swingup")
BEFORE = os.path.join(DIAGNOSTICS, "session26_critic", "npg")


def final(run: str) -> float | None:
    """The run's last deterministic return, None unless it reached the bench's 300 k steps."""
    if not os.path.isdir(run):
        return None
    curve = npg_curve(run)
    return curve[-1][1] if curve and curve[-1][0] >= 299_000 else None


def compare(screen: str, task: str, base_dir: str, base_name: str):
    rows = []
    for seed in range(20):
        trpo_path = find(TRPO, task, seed)
        new = final(os.path.join(HERE, screen, "npg", f"{task}_{seed}"))
        base = final(os.path.join(base_dir, f"{task}_{seed}"))
        if trpo_path and new is not None and base is not None:
            rows.append((seed, trpo_curve(trpo_path)[-1][1], base, new))
    if rows:
        print_comparison(f"{screen}, {task}", rows, base_name, screen)


def main():
    screens = sorted(d for d in os.listdir(HERE) if os.path.isdir(os.path.join(HERE, d, "npg")))
    for screen in screens:
        for task in TASKS:
            compare(screen, task, BEFORE, "DMC_NPG before")
            if screen.startswith("obsnorm_"):
                compare(screen, task, os.path.join(HERE, "obsnorm", "npg"), "obsnorm")
    curves = {}
    for task in TASKS:
        seeds = [s for s in range(20) if final(os.path.join(HERE, "obsnorm", "npg", f"{task}_{s}"))
                 is not None and find(TRPO, task, s)]
        if seeds:
            curves[task] = {"npg": [npg_curve(os.path.join(HERE, "obsnorm", "npg", f"{task}_{s}"))
                                    for s in seeds],
                            "trpo": [trpo_curve(find(TRPO, task, s)) for s in seeds]}
    if curves:
        plot(curves, os.path.join(HERE, "curves.png"))


if __name__ == "__main__":
    main()
