"""The scripted expert's Relocate success on the bottle over N fresh episodes (env seed 4242),
per grasp-site height (m below the centre of mass; the package's was -0.01, now -0.02).
usage (repository root): MUJOCO_GL=egl PYTHONPATH=. python results/pose_eval/bottle_coverage/expert_heights.py 100 -0.01,-0.02,-0.015
"""
import sys
import numpy as np
from tdrl_suite import tasks
from tdrl_suite.expert import demos, placement

n = int(sys.argv[1]); heights = [float(h) for h in sys.argv[2].split(",")]
base = placement.TOP_GRASPS["bottle"][0]
for h in heights:
    placement.TOP_GRASPS["bottle"] = (base._replace(height=h),)
    env = tasks.load("relocate_bottle", seed=4242)
    wins = 0
    for _ in range(n):
        ts = env.reset(); policy = demos.ScriptedPolicy(env); policy.reset(ts)
        while not ts.last():
            ts = env.step(policy(ts))
        wins += env.task.episode_success()
    print(f"height {h}: expert success {wins}/{n}", flush=True)
