"""The scripted expert's Relocate success on the bottle per grasp-site height (m below the
centre of mass; the package's was -0.01, now -0.02).

`fresh N H1,H2,..`: N fresh episodes (env seed 4242, consecutive resets; `expert_heights.txt`).
`scenes N H1,H2,..`: the first N bottle scenes that session 29's replay (`bottle_attempts.json`)
dropped, and the first N it kept (`expert_on_drops.txt`).
usage (repository root): MUJOCO_GL=egl PYTHONPATH=. python results/pose_eval/bottle_coverage/expert_success.py fresh 100 -0.01,-0.02,-0.015
"""
import json
import sys

import numpy as np

from tdrl_suite import tasks
from tdrl_suite.expert import demos, grasps, placement

BASE = placement.TOP_GRASPS["bottle"][0]


def successes(height, scene_seeds=None, episodes=0):
    """Expert successes at `height`: in the scenes of `scene_seeds`, else in `episodes` fresh ones."""
    placement.TOP_GRASPS["bottle"] = (BASE._replace(height=height),)
    env = tasks.load("relocate_bottle", seed=4242 if scene_seeds is None else 0)
    wins = 0
    for scene_seed in scene_seeds if scene_seeds is not None else [None] * episodes:
        if scene_seed is not None:
            env.random_state.seed(scene_seed)
        timestep = env.reset()
        policy = demos.ScriptedPolicy(env)
        policy.reset(timestep)
        while not timestep.last():
            timestep = env.step(policy(timestep))
        wins += env.task.episode_success()
    return wins


mode, n, heights = sys.argv[1], int(sys.argv[2]), [float(h) for h in sys.argv[3].split(",")]
if mode == "fresh":
    for h in heights:
        print(f"height {h}: expert success {successes(h, episodes=n)}/{n}", flush=True)
else:
    rows = json.load(open("results/pose_eval/bottle_coverage/bottle_attempts.json"))
    for outcome in ("drops", "kept"):
        attempts = [r["attempt"] for r in rows if r["outcome"] == outcome][:n]
        seeds = [int(np.random.SeedSequence([0, grasps._SCENE_STREAM, a]).generate_state(1)[0]) for a in attempts]
        for h in heights:
            print(f"{outcome} scenes, height {h}: expert success {successes(h, scene_seeds=seeds)}/{n}", flush=True)
