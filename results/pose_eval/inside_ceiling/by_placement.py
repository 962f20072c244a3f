"""Where run-time affordances outside the training box come from: per feature, and by the
object's placement (quarters of the reset range in x and in y). Run as ceiling.py is,
with the objects as arguments (by_placement.txt: camera bottle)."""
import sys
import numpy as np
from bench import perception as bp
from tdrl_suite import tasks
from tdrl_suite.agents.tdrl import PoseConditionerFactory
from tdrl_suite.models import pose_dataset

libs = pose_dataset.load_libraries()
for obj in sys.argv[1:]:
    box = bp.training_box(obj, "periodic", libs)
    env = tasks.load(f"relocate_{obj}", seed=0)
    cond = PoseConditionerFactory(obj)(env)
    rows = []
    for ep in range(200):
        env.reset()
        xy = env.physics.bind(env.task.prop.body).xpos[:2].copy()
        _, ex = cond(None, np.random.default_rng([0, ep]))
        if not ex["perceived"]:
            continue
        f = bp.prior_features(ex["affordances"], "periodic")
        out = ~((f >= box[0]) & (f <= box[1]))
        for r in range(len(f)):
            rows.append((ep, xy[0], xy[1], out[r].any(), *out[r]))
    a = np.array(rows, float)
    o = a[:, 3] > 0
    print(obj, "inside", 1 - o.mean(), "n", len(a))
    names = bp.FEATURES["periodic"]
    for i, n in enumerate(names):
        print(f"  {n}: outside {a[:, 4+i].sum():.0f}")
    # by placement bins
    for lab, col, edges in (("x", 1, [-0.15, -0.075, 0, 0.075, 0.15]), ("y", 2, [-0.15, -0.0375, 0.075, 0.1875, 0.30])):
        b = np.digitize(a[:, col], edges[1:-1])
        print("  by", lab, [f"{(o[b == k]).mean():.3f}({(b == k).sum()})" for k in range(4)])
