"""Prints the lockstep runs' final deterministic returns on cheetah-run beside sb3-contrib TRPO's
defaults (the same initial weights when the run starts from sb3's), the reverse hybrid and
the closest copy on 2,048-step rollouts, with differences paired by seed, and how far the two
learners' updates agreed (medians over the seeds, by stretch of updates). Run from anywhere."""

import glob
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "session22_cheetah_seeds10_19"))
import summary as session22  # noqa: E402  (its file patterns and loaders)

from bench.learning import mean_and_standard_error, trpo_curve  # noqa: E402  (path set above)

RUNS = {
    "drive_ours": "this NPG driving, from sb3's initial weights",
    "drive_ours_init_ours": "this NPG driving, from its own initial weights",
    "drive_ours_dmc_npg": "DMC_NPG's settings driving, from sb3's initial policy weights",
    "drive_sb3": "sb3's TRPO driving (the reverse hybrid), NPG shadowing",
}
HYBRID = os.path.join(os.path.dirname(HERE), "session24_reverse_hybrid", "cheetah-run_{seed}.json")
AGREEMENT = ("advantage_cosine", "step_cosine", "step_norm_ratio", "ours_explained_variance",
             "sb3_explained_variance")
STRETCHES = ((0, 10), (10, 50), (50, 100), (100, 146))


def load(directory):
    runs = {}
    for path in glob.glob(os.path.join(HERE, directory, "cheetah-run_*.json")):
        with open(path) as f:
            runs[int(os.path.basename(path)[len("cheetah-run_"):-len(".json")])] = json.load(f)
    return runs


def row(name, values, reference):
    mean, error = mean_and_standard_error(values)
    line = f"  {name:52s} {mean:6.1f} ± {error:4.1f}"
    if reference is not None:
        difference, difference_error = mean_and_standard_error([v - r for v, r in zip(values, reference)])
        line += f"; paired difference to TRPO {difference:6.1f} ± {difference_error:4.1f}"
    print(line + "; " + " / ".join(f"{v:.0f}" for v in values))


def main():
    for directory, title in RUNS.items():
        runs = load(directory)
        if not runs:
            continue
        seeds = sorted(runs)
        print(f"{title} ({directory}/): seeds {', '.join(map(str, seeds))} ({len(seeds)})")
        final = [runs[s]["final_return"] for s in seeds]
        trpo = [trpo_curve(session22.find(session22.TRPO, s))[-1][1] for s in seeds]
        # Same initial weights as TRPO's run of the seed (runs from before --init existed started so).
        paired = runs[seeds[0]].get("init", "sb3") == "sb3"
        row("lockstep run", final, trpo if paired else None)
        row("TRPO, defaults (sb3's collection)", trpo, trpo if paired else None)
        hybrid = [s for s in seeds if os.path.exists(HYBRID.format(seed=s))]
        if hybrid:
            row(f"reverse hybrid, seeds {', '.join(map(str, hybrid))}",
                [trpo_curve(HYBRID.format(seed=s))[-1][1] for s in hybrid], None)
            row(f"lockstep run, same seeds", [runs[s]["final_return"] for s in hybrid], None)
        if directory != "drive_ours":
            closest = load("drive_ours")
            row("closest copy driving from sb3's weights, same seeds",
                [closest[s]["final_return"] for s in seeds], None)
        row("closest copy, 2,048-step rollouts (its own initial weights)",
            [trpo_curve(session22.find(session22.CLOSEST_COPY_2048, s))[-1][1] for s in seeds], None)
        for start, end in STRETCHES:
            medians = {key: np.median([r[key] for s in seeds for r in runs[s]["lockstep"][start:end]])
                       for key in AGREEMENT}
            print(f"    updates {start:3d}-{end - 1:3d}: " + ", ".join(f"{k} {v:.3f}" for k, v in medians.items()))


if __name__ == "__main__":
    main()
