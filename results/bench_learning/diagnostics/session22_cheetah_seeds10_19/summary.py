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


# Where each seed's training was kept: TRPO's defaults and DMC_NPG from sessions 11-21 (seeds
# 0-9) and here (10-19); the other learners here (TRPO on whole episodes: seeds 0-3 in session 16).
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


def curves(load, patterns):
    """Each seed's [(env_steps, return), ...]."""
    return [load(find(patterns, seed)) for seed in SEEDS]


def plot(learner_curves):
    figure = Figure(figsize=(6.5, 4.2), layout="tight")
    axis = figure.subplots()
    for name, runs in learner_curves.items():
        length = min(len(c) for c in runs)
        points = np.array([c[:length] for c in runs])
        axis.plot(points[0, :, 0], points[:, :, 1].mean(axis=0), marker="o", markersize=3, label=name)
    axis.set_title(f"cheetah-run, mean deterministic return over {len(SEEDS)} seeds")
    axis.set_xlabel("environment steps")
    axis.set_ylabel("deterministic eval return")
    axis.grid(alpha=0.3)
    axis.legend(loc="lower right", fontsize=8)
    figure.savefig(os.path.join(HERE, "curves.png"), dpi=120)


def main():
    reference_name = "TRPO, defaults (2,048-step rollouts)"
    learner_curves = {
        reference_name: curves(trpo_curve, TRPO),
        "DMC_NPG": curves(npg_curve, DMC_NPG),
        "closest copy of TRPO": curves(npg_curve, CLOSEST_COPY),
        # npg_rollout.py writes the TRPO JSON's layout ({"curve": ...}).
        "closest copy, 2,048-step rollouts": curves(trpo_curve, CLOSEST_COPY_2048),
        "TRPO, n_steps 2000": curves(trpo_curve, TRPO_WHOLE_EPISODES),
    }
    finals = {name: [c[-1][1] for c in runs] for name, runs in learner_curves.items()}
    trpo = finals.pop(reference_name)
    for seeds, label in ((range(10), "seeds 0-9"), (range(10, 20), "seeds 10-19"), (SEEDS, "seeds 0-19")):
        reference = [trpo[s] for s in seeds]
        reference_mean, reference_error = mean_and_standard_error(reference)
        print(f"{label}: TRPO {reference_mean:.1f} ± {reference_error:.1f}")
        for name, all_values in finals.items():
            values = [all_values[s] for s in seeds]
            mean, error = mean_and_standard_error(values)
            ratio, ratio_error = ratio_and_standard_error(values, reference)
            print(f"  {name:34s} {mean:.1f} ± {error:.1f}; ratio {ratio:.2f} ± {ratio_error:.2f}; "
                  f"difference {mean - reference_mean:.1f} ± {np.hypot(error, reference_error):.1f}")
    print("TRPO", " / ".join(f"{v:.0f}" for v in trpo))
    for name, values in finals.items():
        print(name, " / ".join(f"{v:.0f}" for v in values))
    plot(learner_curves)


if __name__ == "__main__":
    main()
