"""Where run-time affordances outside the training box come from: per feature, and by the
object's placement (quarters of the reset range in x and in y). Run as ceiling.py is,
with the objects as arguments (by_placement.txt: camera bottle)."""

import sys

import numpy as np

from bench import perception as bench_perception
from tdrl_suite import tasks
from tdrl_suite.agents.tdrl import PoseConditionerFactory
from tdrl_suite.models import pose_dataset
from tdrl_suite.tasks import relocate

EPISODES = 200

libraries = pose_dataset.load_libraries()
for name in sys.argv[1:]:
    box = bench_perception.training_box(name, "periodic", libraries)
    env = tasks.load(f"relocate_{name}", seed=0)
    conditioner = PoseConditionerFactory(name)(env)
    placements, outside = [], []  # Per affordance: the object's (x, y); outside per feature.
    for episode in range(EPISODES):
        env.reset()
        xy = env.physics.bind(env.task.prop.body).xpos[:2].copy()
        _, extras = conditioner(None, np.random.default_rng([0, episode]))
        if not extras["perceived"]:
            continue
        features = bench_perception.prior_features(extras["affordances"], "periodic")
        outside.extend(~((features >= box[0]) & (features <= box[1])))
        placements.extend([xy] * len(features))
    placements, outside = np.array(placements), np.array(outside)
    any_outside = outside.any(axis=1)
    print(name, "inside", 1 - any_outside.mean(), "n", len(outside))
    for feature, count in zip(bench_perception.FEATURES["periodic"], outside.sum(axis=0)):
        print(f"  {feature}: outside {count:.0f}")
    for axis, (low, high) in enumerate((relocate.OBJECT_X_RANGE, relocate.OBJECT_Y_RANGE)):
        quarter = np.digitize(placements[:, axis], np.linspace(low, high, 5)[1:-1])
        print("  by", "xy"[axis], [f"{any_outside[quarter == k].mean():.3f}({(quarter == k).sum()})"
                                   for k in range(4)])
