"""Prints, per task and seed, the final deterministic returns of sb3-contrib TRPO's defaults,
of `DMC_NPG` as sessions 13-22 trained it, and of `DMC_NPG` with the closest copy's critic
settings (value inputs without time features, unclipped, targets not rescaled; the bench's
`runs` here; `DMC_NPG` itself from session 27 on), with the means, their ratios to TRPO and
the paired difference to the older `DMC_NPG`, and draws `curves.png` (TRPO against the new
settings, mean and one standard deviation over the seeds) beside this file.

Usage: python summary.py [RUNS_DIR] (default: this directory's npg/, where the small outputs
are kept; run from anywhere)."""

import glob
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(os.path.dirname(BENCH)))  # The repository root.
from bench.learning import mean_and_standard_error, npg_curve, plot, ratio_and_standard_error, trpo_curve  # noqa: E402

TASKS = {"cheetah-run": range(20), "walker-walk": range(20), "cartpole-swingup": range(3)}
TRPO = ("trpo/{task}_{seed}.json", "diagnostics/session15_npg_variants/bench_seed3/trpo_{task}_{seed}.json",
        "diagnostics/session17_trpo_seeds/{task}_{seed}.json", "diagnostics/session2*/trpo/{task}_{seed}.json",
        "diagnostics/session21_seeds10_19/*/trpo/{task}_{seed}.json", "diagnostics/session26_critic/trpo/{task}_{seed}.json")
DMC_NPG = ("npg/{task}_{seed}", "diagnostics/session20_seeds/npg/{task}_{seed}",
           "diagnostics/session21_seeds10_19/npg/{task}_{seed}",
           "diagnostics/session21_seeds10_19/cheetah_seed9/npg/{task}_{seed}",
           "diagnostics/session22_cheetah_seeds10_19/npg/{task}_{seed}")


def find(patterns, task, seed, root=BENCH):
    for pattern in patterns:
        found = sorted(glob.glob(os.path.join(root, pattern.format(task=task, seed=seed))))
        if found:
            return found[0]
    return None


def print_comparison(title, rows, base_name, new_name):
    """Prints rows of (seed, TRPO, base, new) final returns: means, ratios, paired difference."""
    seeds, trpo, base, new = map(list, zip(*rows))
    print(f"{title}: {len(rows)} seeds ({', '.join(map(str, seeds))})")
    width = max(len(new_name), len(base_name), len("TRPO defaults"))
    for name, values in (("TRPO defaults", trpo), (base_name, base), (new_name, new)):
        mean, error = mean_and_standard_error(values)
        line = f"  {name:{width}s} {mean:7.1f} ± {error:5.1f}"
        if values is not trpo:
            ratio, spread = ratio_and_standard_error(values, trpo)
            line += f"   ratio to TRPO {ratio:.2f} ± {spread:.2f}"
        print(line)
    difference = np.subtract(new, base)
    mean, error = mean_and_standard_error(difference)
    print(f"  paired {new_name} - {base_name}: {mean:+.1f} ± {error:.1f}; higher on "
          f"{int((difference > 0).sum())} of {len(rows)} seeds")


def main():
    runs = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else HERE
    curves = {}
    for task, seeds in TASKS.items():
        rows, curves[task] = [], {"npg": [], "trpo": []}
        for seed in seeds:
            new_path = find(("npg/{task}_{seed}",), task, seed, runs)
            new = npg_curve(new_path) if new_path else []
            # TRPO from the earlier sessions' records, else from a live bench's runs directory.
            trpo_path = find(TRPO, task, seed) or find(("trpo/{task}_{seed}.json",), task, seed, runs)
            if not new or new[-1][0] < 299_000 or trpo_path is None:
                continue
            trpo = trpo_curve(trpo_path)
            rows.append((seed, trpo[-1][1], npg_curve(find(DMC_NPG, task, seed))[-1][1], new[-1][1]))
            curves[task]["npg"].append(new)
            curves[task]["trpo"].append(trpo)
        if not rows:
            del curves[task]
            continue
        print_comparison(task, rows, "DMC_NPG", "DMC_NPG, closest copy's critic")
    if curves:
        plot(curves, os.path.join(HERE, "curves.png"))


if __name__ == "__main__":
    main()
