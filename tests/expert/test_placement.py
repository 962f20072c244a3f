"""Hand placement: IK puts the grasp site where asked, finger poses by joint name."""

import numpy as np
import pytest

from tdrl_suite import tasks
from tdrl_suite.expert import placement


def test_ik_places_the_grasp_site_with_the_requested_yaw():
    env = tasks.load("relocate_apple", seed=0)
    env.reset()
    ik = placement.ArmIK(env.physics, env.task.hand)
    target = np.array([0.05, 0.1, 0.06])
    q = ik.solve(target, yaw=0.4)
    physics = env.physics
    physics.bind(env.task.hand.joints[:8]).qpos = q
    physics.forward()
    site = physics.bind(env.task.hand.grasp_site)
    np.testing.assert_allclose(site.xpos, target, atol=1e-4)
    rotation = site.xmat.reshape(3, 3) @ ik._initial_rotation.T  # pylint: disable=protected-access
    assert np.isclose(np.arctan2(rotation[1, 0], rotation[0, 0]), 0.4, atol=1e-3)


def test_finger_pose_by_name_and_unknown_joints_raise():
    pose = placement.finger_pose(FFJ2=0.5, THJ0=-0.2)
    assert pose.shape == (22,) and pose[1] == 0.5 and pose[-1] == -0.2 and np.count_nonzero(pose) == 2
    with pytest.raises(ValueError, match="unknown finger joints"):
        placement.finger_pose(XXJ9=1.0)


def test_choose_top_grasp_keeps_the_hand_yaw_within_reach():
    for axis_yaw in np.linspace(-np.pi, np.pi, 13):
        grasp, yaw = placement.choose_top_grasp("banana", axis_yaw)
        assert placement.YAW_RANGE[0] <= yaw <= placement.YAW_RANGE[1]
        assert grasp in placement.TOP_GRASPS["banana"]
