"""Does the pose prior treat a grasp at yaw psi and at psi -+ pi (the same grasp from above)
alike? On light-bulb episode starts with an affordance at |yaw| > 1.3, compares the pose the
shipped prior predicts for those yaws moved by pi across +-pi/2, and moved 0.1 rad inwards.

    MUJOCO_GL=egl PYTHONPATH=. python results/pose_eval/yaw_wrap_check.py   # yaw_wrap_check.txt
"""

import numpy as np

from tdrl_suite import tasks
from tdrl_suite.agents.tdrl import PoseConditionerFactory


def main(episodes: int = 60):
    env = tasks.load("relocate_light_bulb", seed=0)
    conditioner = PoseConditionerFactory("light_bulb")(env)
    prior = conditioner._prior  # pylint: disable=protected-access
    across, inwards = [], []
    for episode in range(episodes):
        env.reset()
        _, extras = conditioner(None, np.random.default_rng([0, episode]))
        affordances, references = np.array(extras["affordances"]), extras["reference_poses"]
        near_edge = np.abs(affordances[:, 5]) > 1.3
        if not extras["perceived"] or not near_edge.any():
            continue
        pose = np.asarray(prior(affordances, references))
        for shift, changes in ((np.pi, across), (0.1, inwards)):
            moved = affordances.copy()
            moved[near_edge, 5] -= np.sign(moved[near_edge, 5]) * shift
            changes.append(np.abs(np.asarray(prior(moved, references)) - pose).max())
    print(f"episode starts with an affordance at |yaw| > 1.3: {len(across)} of {episodes}")
    for name, changes in (("moved by pi across +-pi/2 (the same grasps)", across),
                          ("moved 0.1 rad inwards", inwards)):
        print(f"largest joint change of the predicted pose (rad), yaws {name}: "
              f"median {np.median(changes):.3f}, max {np.max(changes):.3f}")


if __name__ == "__main__":
    main()
