"""The Gymnasium adapter: flat observations, seeding, success info, rendering."""

import warnings

import numpy as np
from gymnasium.utils import env_checker

from tdrl_suite import tasks


def test_passes_gymnasium_env_checker_with_its_warnings_as_errors():
    env = tasks.as_gymnasium(tasks.load("relocate_hammer", horizon=20))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Joint velocities and positions are unbounded: infinite Box bounds are right.
        warnings.filterwarnings("ignore", message=r".*Box observation space m\w+ value is (-)?infinity")
        env_checker.check_env(env, skip_render_check=True)


def test_observations_and_rewards_are_the_dm_env_ones_flattened():
    wrapped = tasks.as_gymnasium(tasks.load("relocate_camera", horizon=10, reward="dense"))
    raw = tasks.load("relocate_camera", horizon=10, reward="dense")
    names = sorted(k for k, v in raw.observation_spec().items() if len(v.shape) <= 1)
    observation, _ = wrapped.reset(seed=3)
    raw.random_state.seed(3)
    timestep = raw.reset()
    flat = lambda o: np.concatenate([np.ravel(o[k]) for k in names])  # noqa: E731
    np.testing.assert_array_equal(observation, flat(timestep.observation))
    assert observation.dtype == wrapped.observation_space.dtype
    actions = np.random.default_rng(0).uniform(-1, 1, (10, 30))
    for action in actions:
        observation, reward, _, _, _ = wrapped.step(action.astype(np.float32))
        timestep = raw.step(action.astype(np.float32).astype(np.float64))
        np.testing.assert_array_equal(observation, flat(timestep.observation))
        assert reward == timestep.reward and np.isfinite(reward)
        assert wrapped.observation_space.contains(observation)


def test_success_is_true_when_the_object_is_held_at_the_target():
    env = tasks.as_gymnasium(tasks.load("relocate_apple", horizon=40))
    env.reset(seed=0)
    dm_env = env.unwrapped_dm_env
    physics, task = dm_env.physics, dm_env.task
    achieved = []
    for _ in range(40):
        # A perfect hold: the object pinned at the target before every step.
        task.prop.set_pose(physics, position=task.target_position(physics), quaternion=[1, 0, 0, 0])
        task.prop.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
        physics.forward()
        _, _, terminated, truncated, info = env.step(np.zeros(30, np.float32))
        achieved.append(info["goal_achieved"])
    assert all(achieved) and truncated and not terminated
    assert info["success"] is True


def test_flat_observations_seeding_and_episode_end():
    env = tasks.as_gymnasium(tasks.load("relocate_bottle", horizon=15))
    observation, _ = env.reset(seed=11)
    assert observation.shape == env.observation_space.shape == (83,)
    again, _ = env.reset(seed=11)
    np.testing.assert_array_equal(observation, again)
    other, _ = env.reset(seed=12)
    assert not np.array_equal(observation, other)
    for step in range(15):
        observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(observation)) and np.isfinite(reward)
        assert "goal_achieved" in info
    assert truncated and not terminated and info["success"] is False


def test_render_shows_the_scene():
    env = tasks.as_gymnasium(tasks.load("relocate_apple"), render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.std() > 5
