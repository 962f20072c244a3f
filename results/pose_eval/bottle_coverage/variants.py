"""The first N bottle scenes that session 29's replay (`bottle_attempts.json`) dropped, grasped
again with one change to the expert's grasp at a time (from the grasp it had then: site 1 cm
below the centre of mass): does the object survive make_grasps' lift and shake?
usage (repository root): MUJOCO_GL=egl PYTHONPATH=. python results/pose_eval/bottle_coverage/variants.py 30
"""
import json, sys, time
import numpy as np
from tdrl_suite import tasks
from tdrl_suite.expert import demos, grasps, placement

rows = json.load(open("results/pose_eval/bottle_coverage/bottle_attempts.json"))
dropped = [r["attempt"] for r in rows if r["outcome"] == "drops"][:int(sys.argv[1]) if len(sys.argv) > 1 else 30]
seed = 0
env = tasks.load("relocate_bottle", seed=seed); env.reset(); task = env.task
ik = grasps.ArmIK(env.physics, task.hand)
contacts = grasps._Contacts(env.physics, task.hand, task.prop)
base = placement.TOP_GRASPS["bottle"][0]._replace(height=-0.01)  # session 29's grasp
VARIANTS = {"as_is": (0.0, base)}
for d in (0.3, -0.3, 0.6, -0.6, 0.8, -0.8):
    VARIANTS[f"yaw{d:+.1f}"] = (d, base)
for h in (-0.02, -0.03):
    VARIANTS[f"height{h}"] = (0.0, base._replace(height=h))
for f in (0.0, -0.015, -0.045):
    VARIANTS[f"forward{f}"] = (0.0, base._replace(forward=f))
for a in (-0.03, 0.03):
    VARIANTS[f"along{a}"] = (0.0, base._replace(along=a))
results = {k: [] for k in VARIANTS}
t0 = time.time()
for attempt in dropped:
    scene_seed = int(np.random.SeedSequence([seed, grasps._SCENE_STREAM, attempt]).generate_state(1)[0])
    for name, (delta, grasp) in VARIANTS.items():
        env.random_state.seed(scene_seed); env.reset(); physics = env.physics
        object_position = physics.bind(task.prop.body).xpos.copy()
        object_yaw = task.prop.spec.resting_yaw(physics.bind(task.prop.body).xquat)
        com = task.object_position(physics)
        plan = demos.plan_grasp(physics, task, ik)
        axis_yaw = demos.object_long_axis_angle(physics, task.prop)
        yaw = float(np.clip(plan.yaw + delta, *placement.YAW_RANGE))
        point = com + placement.grasp_site_offset(grasp, axis_yaw, yaw)
        pl = ik.solve(point, yaw)
        if ik.position_error(pl, point) > demos.REACHED:
            results[name].append("reach"); continue
        grasps._place(env, object_position, object_yaw, pl)
        for _ in range(5):
            grasps._step(env, pl[:6], pl[6:], grasps.PRESHAPE)
        if np.linalg.norm(task.object_position(env.physics) - com) > 0.01:
            results[name].append("overlap"); continue
        closed = grasps._synergy_close(env, pl, contacts)
        if closed is None:
            results[name].append("miss"); continue
        results[name].append("hold" if grasps._lift_and_shake(env, pl, closed[1]) else "drop")
print(f"{len(dropped)} dropped scenes, {time.time()-t0:.0f} s")
for name, r in results.items():
    print(f"{name:16s} hold {r.count('hold'):3d} drop {r.count('drop'):3d} other {len(r)-r.count('hold')-r.count('drop'):3d}")
