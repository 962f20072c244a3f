"""Why the bottle's grasp library lacks some of the yaws perception proposes at run time.

Replays `expert.grasps.synthesize`'s attempts (the same scene seeds, the same steps, in
the same order) and records, per attempt, the object's yaw, perception's first
affordance's yaw (hand convention, as the prior is given it) and what happened to it:
kept, or the first check it failed. Prints both yaws' histograms per outcome.
usage (repository root): MUJOCO_GL=egl PYTHONPATH=. python results/pose_eval/bottle_coverage/attempts.py [OBJECT] [ATTEMPTS] [TAG]
(TAG names the output: `<OBJECT>_attempts<TAG>.json`)
"""
import collections
import json
import sys

import numpy as np

from tdrl_suite import perception, tasks
from tdrl_suite.expert import demos, grasps
from tdrl_suite.models import prior_inputs

object_name = sys.argv[1] if len(sys.argv) > 1 else "bottle"
num_attempts = int(sys.argv[2]) if len(sys.argv) > 2 else 200
tag = sys.argv[3] if len(sys.argv) > 3 else ""
seed = 0  # launch.make_grasps' default
env = tasks.load(f"relocate_{object_name}", seed=seed)
env.reset()
task = env.task
ik = grasps.ArmIK(env.physics, task.hand)
contacts = grasps._Contacts(env.physics, task.hand, task.prop)
rows, kept = [], 0
for attempt in range(num_attempts):
    if kept >= grasps.GRASPS_PER_OBJECT:
        break
    scene_seed = int(np.random.SeedSequence([seed, grasps._SCENE_STREAM, attempt]).generate_state(1)[0])
    env.random_state.seed(scene_seed)
    env.reset()
    physics = env.physics
    object_yaw = float(task.prop.spec.resting_yaw(physics.bind(task.prop.body).xquat))
    row = {"attempt": attempt, "object_yaw": object_yaw, "perceived_yaw": None}
    rows.append(row)
    try:
        percept = perception.perceive(physics, num_affordances=grasps.NUM_PERCEIVED,
                                      seed=np.random.default_rng([scene_seed, 1]))
    except perception.PerceptionError:
        row["outcome"] = "no percept"
        continue
    row["perceived_yaw"] = float(prior_inputs.prior_affordances(percept, grasps.NUM_PERCEIVED)[0, 5])
    object_position = physics.bind(task.prop.body).xpos.copy()
    com = task.object_position(physics)
    plan = demos.plan_grasp(physics, task, ik)
    row["plan_yaw"] = float(plan.yaw)
    placement = ik.solve(plan.grasp_point, plan.yaw)
    if ik.position_error(placement, plan.grasp_point) > demos.REACHED:
        row["outcome"] = "out of reach"
        continue
    grasps._place(env, object_position, object_yaw, placement)
    for _ in range(5):
        grasps._step(env, placement[:6], placement[6:], grasps.PRESHAPE)
    if np.linalg.norm(task.object_position(env.physics) - com) > 0.01:
        row["outcome"] = "hand overlaps"
        continue
    closed = grasps._synergy_close(env, placement, contacts)
    if closed is None:
        row["outcome"] = "fingers miss"
        continue
    if not grasps._lift_and_shake(env, placement, closed[1]):
        row["outcome"] = "drops"
        continue
    grasp = dict(finger_commands=closed[1], placement=placement,
                 object_pose=np.r_[object_position, object_yaw])
    if not grasps.replay_grasp(env, grasp):
        row["outcome"] = "replay drops"
    elif grasps.replay_grasp(env, dict(grasp, finger_commands=grasps.PRESHAPE)):
        row["outcome"] = "holds open"
    else:
        row["outcome"] = "kept"
        kept += 1
json.dump(rows, open(f"results/pose_eval/bottle_coverage/{object_name}_attempts{tag}.json", "w"), indent=0)
outcomes = collections.Counter(r["outcome"] for r in rows)
print(object_name, len(rows), "attempts:", dict(outcomes))
for key, edges in (("object_yaw", np.linspace(-np.pi, np.pi, 9)),
                   ("perceived_yaw", np.linspace(-np.pi / 2, np.pi / 2, 7))):
    print(f"\n{key} bins (rad):", " ".join(f"{e:5.2f}" for e in edges))
    for outcome in sorted(outcomes):
        values = [r[key] for r in rows if r["outcome"] == outcome and r.get(key) is not None]
        print(f"{outcome:14s}", np.histogram(values, edges)[0])
