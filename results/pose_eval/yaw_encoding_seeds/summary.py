"""Prints the linear / periodic yaw encodings' held-out RMSE over three training seeds.

The files are `launch.eval_pose --nohold --json` outputs of priors trained by
`python -m launch.train_pose --seed=S --yaw_encoding=E --output=...` (seed 0 periodic is the
shipped checkpoint; seed 0 linear the one shipped before it), session 29, commit ab93e1b.
    python results/pose_eval/yaw_encoding_seeds/summary.py
"""
import json
import pathlib

import numpy as np

here = pathlib.Path(__file__).parent
methods = ("transformer", "mlp", "nearest_neighbour", "mean_reference")
print("worst-joint RMSE, % of range, held-out tuples; then the transformer's mean over joints")
for encoding in ("linear", "periodic"):
    worst, means = {m: [] for m in methods}, []
    for seed in range(3):
        text = (here / f"{encoding}_seed{seed}.txt").read_text().splitlines()
        summary = json.loads(text[-1])
        for m in methods:
            worst[m].append(summary["worst_joint_rmse_pct"][m])
        means.append(float(next(line for line in text if line.startswith("mean ")).split("|")[1].split()[1]))
    print(f"{encoding:9s}" + "".join(f"  {m} {' / '.join(f'{v:.2f}' for v in worst[m])} (mean {np.mean(worst[m]):.2f})"
                                     for m in methods[:2])
          + f"  transformer mean over joints {' / '.join(f'{v:.2f}' for v in means)} (mean {np.mean(means):.2f})")
