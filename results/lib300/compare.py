"""The recipe's runs on the 300-grasp library against the same seeds on the 100-grasp one.

    python results/lib300/compare.py > results/lib300/comparison.txt

Reads each run's two held-out success rates (`eval.json`: set 0, `eval_seed1.json`: set 1)
from `results/runs/<object>_lib300_s<seed>/` and `results/runs/<object>_1p5m_s<seed>/` (or the
run `results/sweep/` links for that seed, when the seed's run was resumed from 1 M steps), and
prints them per seed, then per object the mean over seeds and sets and the paired difference.
"""

import json
import os

import numpy as np

RESULTS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rates(run_dir):
    success = []
    for name in ("eval.json", "eval_seed1.json"):
        with open(os.path.join(run_dir, name)) as f:
            success.append(json.load(f)["success_rate"])
    return success


def old_run(object_name, seed):
    return os.path.realpath(os.path.join(RESULTS, "sweep", f"relocate_{object_name}_tdrl_dapg_{seed}"))


new_runs = sorted(name for name in os.listdir(os.path.join(RESULTS, "runs")) if "_lib300_s" in name)
by_object = {}
print(f"{'run':22s} {'300 grasps':>12s} {'100 grasps':>12s}   (held-out sets 0 / 1; 100-grasp run)")
for name in new_runs:
    object_name, seed = name.split("_lib300_s")
    new, old = rates(os.path.join(RESULTS, "runs", name)), rates(old_run(object_name, seed))
    by_object.setdefault(object_name, []).append((new, old))
    print(f"{name:22s} {new[0]:5.2f} / {new[1]:4.2f} {old[0]:5.2f} / {old[1]:4.2f}   "
          f"{os.path.basename(old_run(object_name, seed))}")
print()
print(f"{'object':12s} {'seeds':>5s} {'300 grasps':>11s} {'100 grasps':>11s} {'difference':>11s} "
      f"{'higher/level/lower sets':>24s}")
for object_name, pairs in by_object.items():
    new, old = (np.array([p[i] for p in pairs]).ravel() for i in (0, 1))
    difference = new - old
    print(f"{object_name:12s} {len(pairs):5d} {new.mean():11.3f} {old.mean():11.3f} "
          f"{difference.mean():+11.3f} {f'{(difference > 0).sum()}/{(difference == 0).sum()}/{(difference < 0).sum()}':>24s}")
