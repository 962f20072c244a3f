"""Prints each run's critic shortfall: sb3's explained variance of its λ-returns minus this
NPG's, averaged over updates 50-96 (the span a 200 k-step screen run covers), per seed.
Run from anywhere; reads every run directory here (``screen_dmc_npg_value/`` holds
``<change>_<seed>.json``)."""

import glob
import json
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
FIRST, LAST = 50, 97


def shortfall(path):
    with open(path) as f:
        updates = json.load(f)["lockstep"][FIRST:LAST]
    return float(np.mean([u["sb3_explained_variance"] - u["ours_explained_variance"] for u in updates]))


def main():
    for directory in sorted(d for d in glob.glob(os.path.join(HERE, "*")) if os.path.isdir(d)):
        groups = {}
        for path in glob.glob(os.path.join(directory, "*.json")):
            name, seed = os.path.basename(path)[:-len(".json")].rsplit("_", 1)
            groups.setdefault(name, {})[int(seed)] = shortfall(path)
        for name, values in sorted(groups.items()):
            label = os.path.basename(directory) + ("" if name == "cheetah-run" else f" / {name}")
            print(f"{label:34s} mean {np.mean(list(values.values())):.4f}; "
                  + ", ".join(f"seed {s} {values[s]:.3f}" for s in sorted(values)))


if __name__ == "__main__":
    main()
