"""How far outside the training box the camera's and bottle's outside affordances lie,
against the noise the prior is trained with (`train_pose.TrainConfig.affordance_noise`).

    MUJOCO_GL=egl PYTHONPATH=. python results/pose_eval/inside_ceiling/excess.py [objects ...]

For each object: the run-time affordances of `bench.perception --distribution` (200 episodes,
its seed), the rows outside the training tuples' box, and per feature how far beyond the box's
edge they lie, in units of that feature's training-noise std; then the fraction inside the
1-99 % box of inputs like those the network is trained on (the training tuples with one draw
of the noise `train_pose.train` adds, seed 0), a different box from the issue's.
"""

import sys

import numpy as np

from bench import perception as bench
from tdrl_suite.models import pose_dataset, train_pose
from tdrl_suite.models.pose_transformer import affordance_features

ENCODING = "periodic"
names = sys.argv[1:] or ["camera", "bottle"]
libraries = pose_dataset.load_libraries()
noise = np.asarray(train_pose.TrainConfig.affordance_noise)
# Std of the noise in each periodic feature: x, y, z, roll, pitch as given; cos / sin of
# twice the yaw get at most twice the yaw's std.
feature_noise = np.r_[noise[:5], 2 * noise[5], 2 * noise[5]]
for name in names:
    box = bench.training_box(name, ENCODING, libraries)
    features = bench.prior_features(bench.run_time_affordances(f"relocate_{name}", 200), ENCODING)
    outside = (features < box[0]) | (features > box[1])
    excess = np.maximum(box[0] - features, features - box[1]).clip(0) / feature_noise
    print(f"{name}: {outside.any(1).sum()} of {len(features)} run-time rows outside the box")
    for j, label in enumerate(bench.FEATURES[ENCODING]):
        if outside[:, j].any():
            e = excess[outside[:, j], j]
            print(f"  {label:8s} {outside[:, j].sum():3d} rows, beyond the edge by a median "
                  f"{np.median(e):.2f} and at most {e.max():.2f} training-noise stds")
    clean = pose_dataset.make_tuples({name: libraries[name]}, "train")[0]
    rng = np.random.default_rng(0)
    noisy = clean + rng.standard_normal(clean.shape) * noise
    noisy_box = bench.percentile_box(bench.prior_features(noisy, ENCODING), ENCODING)
    print(f"  inside the box of the noisy training inputs: "
          f"{bench.inside_fractions(features, noisy_box)[-1]:.3f} "
          f"(the issue's box, clean tuples: {bench.inside_fractions(features, box)[-1]:.3f})")
