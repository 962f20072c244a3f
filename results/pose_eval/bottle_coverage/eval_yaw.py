"""Per-episode success of a shipped policy against the object's yaw at reset.

    MUJOCO_GL=egl python -m launch.evaluate --shipped=relocate_bottle --episodes=100 --output_dir=DIR
    MUJOCO_GL=egl PYTHONPATH=. python results/pose_eval/bottle_coverage/eval_yaw.py relocate_bottle DIR/eval_episodes.csv
(session 29: shipped_bottle_eval_episodes.csv, eval_yaw.txt; the shipped bottle policy, seed 2's run.)
"""
import csv, sys
import numpy as np
from tdrl_suite import tasks
from tdrl_suite.agents import reseed_environment
task, path = sys.argv[1], sys.argv[2]
env = tasks.load(task, seed=0)
rows = list(csv.DictReader(open(path)))
yaws, ok = [], []
for r in rows:
    assert reseed_environment(env, int(r["seed"]))
    env.reset()
    yaws.append(float(env.task.prop.spec.resting_yaw(env.physics.bind(env.task.prop.body).xquat)))
    ok.append(r["success"] == "True")
yaws, ok = np.array(yaws), np.array(ok)
edges = np.linspace(-np.pi, np.pi, 9)
print("object yaw bins", np.round(edges, 2))
print("episodes ", np.histogram(yaws, edges)[0])
print("failures ", np.histogram(yaws[~ok], edges)[0])
