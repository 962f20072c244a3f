"""The scripted expert's Relocate success in the first N bottle scenes that session 29's
replay (`bottle_attempts.json`) dropped, and in the first N it kept, per grasp-site height.
usage (repository root): MUJOCO_GL=egl PYTHONPATH=. python results/pose_eval/bottle_coverage/expert_on_drops.py 20 -0.01,-0.02
"""
import json, sys
import numpy as np
from tdrl_suite import tasks
from tdrl_suite.expert import demos, grasps, placement

rows = json.load(open("results/pose_eval/bottle_coverage/bottle_attempts.json"))
n = int(sys.argv[1])
heights = [float(h) for h in sys.argv[2].split(",")]
for outcome in ("drops", "kept"):
    attempts = [r["attempt"] for r in rows if r["outcome"] == outcome][:n]
    for h in heights:
        placement.TOP_GRASPS["bottle"] = (placement.TOP_GRASPS["bottle"][0]._replace(height=h),)
        env = tasks.load("relocate_bottle", seed=0)
        wins = 0
        for attempt in attempts:
            scene_seed = int(np.random.SeedSequence([0, grasps._SCENE_STREAM, attempt]).generate_state(1)[0])
            env.random_state.seed(scene_seed)
            ts = env.reset()
            policy = demos.ScriptedPolicy(env); policy.reset(ts)
            for _ in range(200):
                ts = env.step(policy(ts))
                if ts.last(): break
            wins += env.task.episode_success()
        print(f"{outcome} scenes, height {h}: expert success {wins}/{len(attempts)}", flush=True)
