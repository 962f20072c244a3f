"""Every registered Relocate task: loading, episodes, determinism, initial states."""

import numpy as np
import pytest

from tdrl_suite import tasks
from tdrl_suite.tasks import hand, relocate

_RESETS = 100


def _random_episode(env, seed, steps=None):
    rng = np.random.default_rng(seed)
    spec = env.action_spec()
    timestep = env.reset()
    observations, rewards = [timestep.observation], []
    while not timestep.last() and (steps is None or len(rewards) < steps):
        timestep = env.step(rng.uniform(spec.minimum, spec.maximum))
        observations.append(timestep.observation)
        rewards.append(timestep.reward)
    return observations, rewards, timestep


def _hold_start_pose_action(env):
    """The action that keeps the arm at its start pose against gravity, fingers open."""
    control = np.zeros(30)
    control[:6] = hand.arm_hold_control(env.physics, env.task.hand, np.zeros(6))
    return env.task.control_to_action(control)


def test_unknown_task_lists_valid_names():
    with pytest.raises(ValueError) as error:
        tasks.load("relocate_teapot")
    for name in tasks.ALL_TASKS:
        assert name in str(error.value)


def test_registry_has_six_objects():
    assert tasks.ALL_TASKS == ("relocate_apple", "relocate_banana", "relocate_light_bulb",
                               "relocate_camera", "relocate_hammer", "relocate_bottle")


def test_unknown_reward_lists_valid_rewards():
    with pytest.raises(ValueError, match="dense, sparse, pose"):
        tasks.load("relocate_apple", reward="shaped")


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_full_random_episode_matches_spec(name):
    env = tasks.load(name, seed=0)
    observations, rewards, last = _random_episode(env, seed=0)
    assert len(rewards) == relocate.DEFAULT_HORIZON
    assert last.last()
    spec = env.observation_spec()
    assert set(spec) == {"hand_joint_positions", "hand_joint_velocities", "palm_position",
                         "object_position", "object_orientation", "target_position",
                         "palm_to_object", "palm_to_target", "object_to_target", "time_fraction"}
    for observation in observations:
        for key, value in observation.items():
            assert value.shape == spec[key].shape, key
            assert np.all(np.isfinite(value)), key
    assert np.all(np.isfinite(rewards))
    # Dense reward bounds: at most 1 + 30 bonus, at least -0.1 * a few metres - 1.
    assert np.all(np.array(rewards) <= 31.0) and np.all(np.array(rewards) > -3.0)


def test_time_fraction_counts_the_episode_from_zero_to_one():
    env = tasks.load("relocate_apple", seed=0, horizon=20)
    observations, _, _ = _random_episode(env, seed=0)
    times = np.array([o["time_fraction"][0] for o in observations])
    np.testing.assert_allclose(times, np.arange(21) / 20)
    env.reset()
    assert env.reset().observation["time_fraction"][0] == 0.0


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_same_seed_same_episode_and_different_seeds_differ(name):
    first, _, _ = _random_episode(tasks.load(name, seed=7), seed=1, steps=50)
    second, _, _ = _random_episode(tasks.load(name, seed=7), seed=1, steps=50)
    other, _, _ = _random_episode(tasks.load(name, seed=8), seed=1, steps=50)
    for a, b in zip(first, second):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    assert not np.allclose(first[0]["object_position"], other[0]["object_position"])


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_resets_stay_inside_ranges_and_object_rests(name):
    env = tasks.load(name, seed=3)
    rest_height = env.task.prop.spec.rest_height
    for _ in range(_RESETS):
        observation = env.reset().observation
        target = observation["target_position"]
        frame = env.physics.bind(env.task.prop.body).xpos
        assert relocate.OBJECT_X_RANGE[0] <= frame[0] <= relocate.OBJECT_X_RANGE[1]
        assert relocate.OBJECT_Y_RANGE[0] <= frame[1] <= relocate.OBJECT_Y_RANGE[1]
        assert frame[2] == pytest.approx(rest_height)
        for value, (low, high) in zip(target, (relocate.TARGET_X_RANGE, relocate.TARGET_Y_RANGE,
                                               relocate.TARGET_Z_RANGE)):
            assert low <= value <= high
        np.testing.assert_array_equal(observation["hand_joint_positions"], 0.0)
    # With the hand held at its start pose, far above, the object stays where it was
    # put: no sinking, no flying, no sliding.
    start = env.physics.bind(env.task.prop.body).xpos.copy()
    for _ in range(50):
        env.step(_hold_start_pose_action(env))
    end = env.physics.bind(env.task.prop.body).xpos
    assert abs(end[2] - start[2]) < 0.003, "object sank or flew"
    assert np.linalg.norm(end[:2] - start[:2]) < 0.005, "object slid"
