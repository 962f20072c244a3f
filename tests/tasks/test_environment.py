"""The lean environment steps exactly as composer.Environment (its fast path reads composer internals)."""

import numpy as np
import pytest
from dm_control import composer

from tdrl_suite import tasks


@pytest.mark.parametrize("name", ["relocate_hammer", "relocate_camera"])
def test_lean_environment_matches_composer_on_the_same_seed_and_actions(name):
    lean = tasks.load(name, seed=3, reward="dense", horizon=30)
    assert lean._fast_path  # pylint: disable=protected-access
    reference = composer.Environment(tasks.build_task(name, reward="dense", horizon=30), random_state=3,
                                     strip_singleton_obs_buffer_dim=True,
                                     recompile_mjcf_every_episode=False)
    actions = np.random.default_rng(0).uniform(-1, 1, (2, 30, 30))
    for episode in actions:
        first, expected = lean.reset(), reference.reset()
        assert first.observation.keys() == expected.observation.keys()
        for key, value in expected.observation.items():
            np.testing.assert_array_equal(first.observation[key], value, err_msg=key)
        for action in episode:
            got, want = lean.step(action), reference.step(action)
            assert (got.step_type, got.reward, got.discount) == (want.step_type, want.reward, want.discount)
            for key, value in want.observation.items():
                np.testing.assert_array_equal(got.observation[key], value, err_msg=key)
        assert got.last()
