"""The Gymnasium adapter: flat observations, seeding, success info, rendering."""

import numpy as np
from gymnasium.utils import env_checker

from tdrl_suite import tasks


def test_passes_gymnasium_env_checker():
    env = tasks.as_gymnasium(tasks.load("relocate_hammer", horizon=20))
    env_checker.check_env(env, skip_render_check=True)


def test_flat_observations_seeding_and_episode_end():
    env = tasks.as_gymnasium(tasks.load("relocate_bottle", horizon=15))
    observation, _ = env.reset(seed=11)
    assert observation.shape == env.observation_space.shape == (82,)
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
