"""Prints this directory's walker-walk table and draws curves.png from the runs kept under
results/bench_learning (run from anywhere: paths are relative to this file)."""

import glob
import os
import sys

import numpy as np
from matplotlib.figure import Figure

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(os.path.dirname(BENCH)))  # The repository root.
from bench.learning import mean_and_standard_error, npg_curve, trpo_curve  # noqa: E402

SEEDS = range(10)

def trpo_default(seed):
    for pattern in (f"trpo/walker-walk_{seed}.json",
                    f"diagnostics/*/trpo/walker-walk_{seed}.json",
                    f"diagnostics/*/*/trpo_walker-walk_{seed}.json",
                    f"diagnostics/session17_trpo_seeds/walker-walk_{seed}.json"):
        found = glob.glob(os.path.join(BENCH, pattern))
        if found:
            return trpo_curve(found[0])
    raise FileNotFoundError(f"TRPO walker-walk seed {seed}")


def trpo_whole_episodes(seed):
    for directory in ("session16_rollout_layout", "session21_closest_copy"):
        path = os.path.join(BENCH, "diagnostics", directory, "trpo_n_steps_2000", f"walker-walk_{seed}.json")
        if os.path.exists(path):
            return trpo_curve(path)
    raise FileNotFoundError(f"TRPO n_steps 2000 walker-walk seed {seed}")


LEARNERS = {
    "DMC_NPG": lambda s: npg_curve(
        os.path.join(BENCH, "diagnostics", "session20_seeds", "npg", f"walker-walk_{s}")),
    "closest copy, whole episodes": lambda s: npg_curve(os.path.join(HERE, "npg", f"walker-walk_{s}")),
    # npg_rollout.py writes the TRPO JSON's layout ({"curve": ...}).
    "closest copy, 2,048-step rollouts": lambda s: trpo_curve(
        os.path.join(HERE, "npg_rollout_2048", f"walker-walk_{s}_r2048.json")),
    "TRPO, whole episodes (n_steps 2000)": trpo_whole_episodes,
    "TRPO, defaults (2,048-step rollouts)": trpo_default,
}


def main():
    figure = Figure(figsize=(6.5, 4.2), layout="tight")
    axis = figure.subplots()
    for name, load in LEARNERS.items():
        curves = [load(s) for s in SEEDS]
        finals = [c[-1][1] for c in curves]
        mean, standard_error = mean_and_standard_error(finals)
        print(f"{name:38s} {' / '.join(f'{v:.0f}' for v in finals)}  mean {mean:.1f} ± {standard_error:.1f}")
        length = min(len(c) for c in curves)
        points = np.array([c[:length] for c in curves])
        axis.plot(points[0, :, 0], points[:, :, 1].mean(axis=0), marker="o", markersize=3, label=name)
    axis.set_title("walker-walk, mean deterministic return over 10 seeds")
    axis.set_xlabel("environment steps")
    axis.set_ylabel("deterministic eval return")
    axis.grid(alpha=0.3)
    axis.legend(loc="lower right", fontsize=8)
    figure.savefig(os.path.join(HERE, "curves.png"), dpi=120)


if __name__ == "__main__":
    main()
