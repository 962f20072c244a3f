"""`DMC_NPG` (sb3's critic settings, session 27 on) on TRPO's rollout layout, cheetah-run.

Session 16 fed the NPG of its time 2,048-step rollouts that run across episode ends
(`../session16_rollout_layout/npg_rollout.py`) and found it learned no better than on whole
episodes. Its critic then read time features, clipped inputs and rescaled targets; the
current `DMC_NPG` has sb3's critic. Here the same script, the package of commit 8eb8ee1,
runs the current `DMC_NPG` with ROLLOUT 2048 (TRPO's layout) and ROLLOUT 2000 (two whole
episodes, `DMC_NPG`'s own, on the script's episode seeds) on seeds 0-19; both are set
beside TRPO's defaults and `launch.run`'s `DMC_NPG` on the same seeds
(`../session26_critic/`). Final deterministic return over 10 episodes at ~300 k steps.

Usage: python summary.py [DIR] (default: this directory's runs/, where the JSON outputs are kept).
"""
import glob
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(os.path.dirname(BENCH)))  # The repository root.
from bench.learning import mean_and_standard_error, npg_curve, ratio_and_standard_error, trpo_curve  # noqa: E402

sys.path.insert(0, os.path.join(BENCH, "diagnostics", "session26_critic"))
from summary import TRPO, find  # noqa: E402

TASK = "cheetah-run"


def final(path):
    return json.load(open(path))["final_return"]


def line(name, values, trpo):
    mean, error = mean_and_standard_error(values)
    ratio, spread = ratio_and_standard_error(values, trpo)
    return f"  {name:38s} {mean:7.1f} ± {error:5.1f}   ratio to TRPO {ratio:.2f} ± {spread:.2f}"


def paired(name, new, base):
    difference = np.subtract(new, base)
    mean, error = mean_and_standard_error(difference)
    return (f"  paired {name}: {mean:+.1f} ± {error:.1f}; higher on "
            f"{int((difference > 0).sum())} of {len(difference)} seeds")


def main():
    runs = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else os.path.join(HERE, "runs")
    rows = []
    for seed in range(20):
        paths = [os.path.join(runs, f"{TASK}_{seed}_r{r}.json") for r in (2048, 2000)]
        if not all(os.path.exists(p) for p in paths):
            continue
        trpo = trpo_curve(find(TRPO, TASK, seed))[-1][1]
        launch_run = npg_curve(find(("diagnostics/session26_critic/npg/{task}_{seed}",), TASK, seed))[-1][1]
        rows.append((seed, trpo, launch_run, final(paths[1]), final(paths[0])))
    seeds, trpo, launch_run, whole, across = map(list, zip(*rows))
    print(f"{TASK}: {len(rows)} seeds ({', '.join(map(str, seeds))})")
    mean, error = mean_and_standard_error(trpo)
    print(f"  {'TRPO defaults':38s} {mean:7.1f} ± {error:5.1f}")
    print(line("DMC_NPG, launch.run", launch_run, trpo))
    print(line("DMC_NPG, script, whole episodes (2000)", whole, trpo))
    print(line("DMC_NPG, script, TRPO's layout (2048)", across, trpo))
    print(paired("2048 - 2000 (the layout)", across, whole))
    print(paired("script 2000 - launch.run (episode seeds)", whole, launch_run))
    print(paired("2048 - TRPO defaults", across, trpo))


if __name__ == "__main__":
    main()
