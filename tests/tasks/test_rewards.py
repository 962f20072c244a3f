"""Each reward kind equals a hand computation from the physics state."""

import numpy as np
import pytest

from tdrl_suite import tasks
from tdrl_suite.tasks import rewards


def _states(env, steps=60, seed=0):
    """(palm, object, target, fingers, step, reward) along a random episode, read
    through MJCF bindings rather than the task's cached indices."""
    rng = np.random.default_rng(seed)
    env.reset()
    if env.task.reward_kind == "pose":
        env.task.set_target_pose(rng.uniform(0, 1, 22))
    out = []
    for _ in range(steps):
        timestep = env.step(rng.uniform(-1, 1, 30))
        physics = env.physics
        out.append((physics.bind(env.task.hand.grasp_site).xpos.copy(),
                    physics.bind(env.task.prop.center_of_mass_site).xpos.copy(),
                    physics.bind(env.task.arena.target_site).xpos.copy(),
                    physics.bind(env.task.hand.finger_joints).qpos.copy(),
                    env.task.step_count, timestep.reward))
    return out


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_dense_reward_is_dapg_with_correct_sign(name):
    env = tasks.load(name, seed=1, reward="dense")
    for palm, obj, target, _, _, reward in _states(env):
        expected = -0.1 * np.linalg.norm(palm - obj)
        if obj[2] > 0.04:
            expected += 1 - 0.5 * np.linalg.norm(palm - target) - 0.5 * np.linalg.norm(obj - target)
        distance = np.linalg.norm(obj - target)
        expected += 10 * (distance < 0.1) + 20 * (distance < 0.05)
        assert reward == pytest.approx(expected, abs=1e-9)


def test_dense_reward_terms_by_hand():
    palm, obj, target = np.array([0, 0, 0.1]), np.array([0, 0, 0.02]), np.array([0, 0, 0.3])
    assert rewards.dense_reward(palm, obj, target) == pytest.approx(-0.1 * 0.08)
    lifted = np.array([0, 0, 0.28])
    assert rewards.dense_reward(palm, lifted, target) == pytest.approx(
        -0.1 * 0.18 + 1 - 0.5 * 0.2 - 0.5 * 0.02 + 30)


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_sparse_reward_is_minus_object_target_distance(name):
    env = tasks.load(name, seed=2, reward="sparse")
    for _, obj, target, _, _, reward in _states(env):
        assert reward == pytest.approx(-np.linalg.norm(obj - target), abs=1e-12)


def test_pose_reward_follows_eq6_before_and_after_switch():
    config = rewards.PoseRewardConfig(joint_weight=2.0, reach_weight=0.5, relocate_weight=1.5)
    env = tasks.load("relocate_apple", seed=3, reward="pose", horizon=40, pose_reward_config=config)
    assert env.task.switch_step == 6  # 15 % of 40.
    env.reset()
    pose = np.linspace(0, 1, 22)
    env.task.set_target_pose(pose)
    rng = np.random.default_rng(0)
    for _ in range(40):
        reward = env.step(rng.uniform(-1, 1, 30)).reward
        physics, task = env.physics, env.task
        palm, obj, target = task.palm_position(physics), task.object_position(physics), task.target_position(physics)
        fingers = physics.bind(task.hand.finger_joints).qpos
        if task.step_count <= 6:
            expected = -2.0 * np.mean((fingers - pose) ** 2)
        else:
            distance = np.linalg.norm(obj - target)
            expected = (-0.5 * np.linalg.norm(palm - obj) - 1.5 * distance + (obj[2] > 0.04)
                        + 10 * (distance < 0.1) + 20 * (distance < 0.05))
        assert reward == pytest.approx(expected, abs=1e-9)


def test_pose_reward_without_bonuses_is_pure_distance():
    config = rewards.PoseRewardConfig(bonuses=False, switch_step=0)
    palm, obj, target = np.zeros(3), np.array([0, 0, 0.3]), np.array([0, 0, 0.32])
    reward = rewards.pose_reward(1, 0, np.zeros(22), np.zeros(22), palm, obj, target, config)
    assert reward == pytest.approx(-0.5 * 0.3 - 1.0 * 0.02)


def test_pose_reward_without_target_pose_is_a_clear_error():
    env = tasks.load("relocate_apple", seed=0, reward="pose")
    env.reset()
    with pytest.raises(RuntimeError, match="set_target_pose"):
        env.step(np.zeros(30))


def test_bad_target_pose_and_switch_step_raise():
    env = tasks.load("relocate_apple", seed=0, reward="pose")
    with pytest.raises(ValueError, match="22"):
        env.task.set_target_pose(np.zeros(21))
    with pytest.raises(ValueError, match="switch_step"):
        tasks.load("relocate_apple", reward="pose", horizon=10,
                   pose_reward_config=rewards.PoseRewardConfig(switch_step=11))
