"""Prints cheetah-run's final deterministic returns over seeds 0-19 for every learner kept
under results/bench_learning, and each one's ratio to sb3-contrib TRPO's defaults, and
draws their mean curves into curves.png (run from anywhere: paths are relative to this
file)."""

import glob
import os
import sys

import numpy as np
from matplotlib.figure import Figure

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(os.path.dirname(BENCH)))  # The repository root.
from bench.learning import (mean_and_standard_error, npg_curve, ratio_and_standard_error,  # noqa: E402
                            trpo_curve)

SEEDS = range(20)


def find(patterns, seed):
    for pattern in patterns:
        found = sorted(glob.glob(os.path.join(BENCH, pattern.format(seed=seed))))
        if found:
            return found[0]
    raise FileNotFoundError(f"cheetah-run seed {seed}: none of {patterns}")


# Where each seed's training was kept: session 20 (seeds 0-8), session 21 (9), here (10-19).
TRPO = ("trpo/cheetah-run_{seed}.json", "diagnostics/session15_npg_variants/bench_seed3/trpo_cheetah-run_{seed}.json",
        "diagnostics/session17_trpo_seeds/cheetah-run_{seed}.json", "diagnostics/session2*/trpo/cheetah-run_{seed}.json",
        "diagnostics/session21_seeds10_19/cheetah_seed9/trpo/cheetah-run_{seed}.json")
DMC_NPG = ("diagnostics/session20_seeds/npg/cheetah-run_{seed}",
           "diagnostics/session21_seeds10_19/cheetah_seed9/npg/cheetah-run_{seed}",
           "diagnostics/session22_cheetah_seeds10_19/npg/cheetah-run_{seed}")
CLOSEST_COPY = ("diagnostics/session22_cheetah_seeds10_19/closest_copy/cheetah-run_{seed}",)
CLOSEST_COPY_2048 = ("diagnostics/session22_cheetah_seeds10_19/closest_copy_r2048/cheetah-run_{seed}_r2048.json",)
TRPO_WHOLE_EPISODES = ("diagnostics/session16_rollout_layout/trpo_n_steps_2000/cheetah-run_{seed}.json",
                       "diagnostics/session22_cheetah_seeds10_19/trpo_n_steps_2000/cheetah-run_{seed}.json")


def finals(load, patterns, seeds):
    return [load(find(patterns, seed))[-1][1] for seed in seeds]


def plot(learners):
    figure = Figure(figsize=(6.5, 4.2), layout="tight")
    axis = figure.subplots()
    for name, (load, patterns) in learners.items():
        curves = [load(find(patterns, seed)) for seed in SEEDS]
        length = min(len(c) for c in curves)
        points = np.array([c[:length] for c in curves])
        axis.plot(points[0, :, 0], points[:, :, 1].mean(axis=0), marker="o", markersize=3, label=name)
    axis.set_title(f"cheetah-run, mean deterministic return over {len(SEEDS)} seeds")
    axis.set_xlabel("environment steps")
    axis.set_ylabel("deterministic eval return")
    axis.grid(alpha=0.3)
    axis.legend(loc="lower right", fontsize=8)
    figure.savefig(os.path.join(HERE, "curves.png"), dpi=120)


def main():
    trpo = finals(trpo_curve, TRPO, SEEDS)
    learners = {"DMC_NPG": (npg_curve, DMC_NPG), "closest copy of TRPO": (npg_curve, CLOSEST_COPY),
                # npg_rollout.py writes the TRPO JSON's layout ({"curve": ...}).
                "closest copy, 2,048-step rollouts": (trpo_curve, CLOSEST_COPY_2048),
                "TRPO, n_steps 2000": (trpo_curve, TRPO_WHOLE_EPISODES)}
    for seeds, label in ((range(10), "seeds 0-9"), (range(10, 20), "seeds 10-19"), (SEEDS, "seeds 0-19")):
        reference = [trpo[s] for s in seeds]
        print(f"{label}: TRPO {'%.1f ± %.1f' % mean_and_standard_error(reference)}")
        for name, (load, patterns) in learners.items():
            values = finals(load, patterns, seeds)
            mean, error = mean_and_standard_error(values)
            ratio, ratio_error = ratio_and_standard_error(values, reference)
            difference_error = np.hypot(error, mean_and_standard_error(reference)[1])
            print(f"  {name:34s} {mean:.1f} ± {error:.1f}; ratio {ratio:.2f} ± {ratio_error:.2f}; "
                  f"difference {mean - np.mean(reference):.1f} ± {difference_error:.1f}")
    print("TRPO", " / ".join(f"{v:.0f}" for v in trpo))
    for name, (load, patterns) in learners.items():
        print(name, " / ".join(f"{v:.0f}" for v in finals(load, patterns, SEEDS)))
    plot({"TRPO, defaults (2,048-step rollouts)": (trpo_curve, TRPO), **learners})


if __name__ == "__main__":
    main()
