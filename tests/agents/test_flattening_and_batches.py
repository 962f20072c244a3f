"""Observation flattening, batching and seeding: the rules every agent relies on."""

import collections

import numpy as np
import pytest

from tdrl_suite.agents import environment_loop, flattening, types, workers


def test_flatten_observation_orders_keys_and_recurses():
    observation = collections.OrderedDict(
        velocity=np.array([3.0, 4.0]),
        position=np.array([[1.0], [2.0]]),
        nested={"b": 6.0, "a": np.array([5.0])},
    )
    flat = flattening.flatten_observation(observation)
    np.testing.assert_array_equal(flat, [5.0, 6.0, 1.0, 2.0, 3.0, 4.0])
    assert flat.dtype == np.float32
    reordered = dict(reversed(list(observation.items())))
    np.testing.assert_array_equal(flattening.flatten_observation(reordered), flat)


def test_flatten_observation_rejects_non_numeric():
    with pytest.raises(ValueError, match=r"observation\['name'\].*dtype"):
        flattening.flatten_observation({"name": np.array(["apple"])})


def test_flat_observation_size_matches_suite_observations():
    environment = workers.SuiteEnvironmentFactory("point_mass", "easy")(0)
    size = flattening.flat_observation_size(environment.observation_spec())
    assert flattening.flatten_observation(environment.reset().observation).shape == (size,)


def _trajectory(length, version=0, obs_dim=2):
    return types.Trajectory(
        observations=np.ones((length + 1, obs_dim), np.float32),
        actions=np.ones((length, 1), np.float32),
        rewards=np.arange(length, dtype=np.float32),
        terminated=False,
        version=version,
        episode_seed=0,
        extras={},
    )


def test_batch_pads_and_masks():
    batch = types.Batch.from_trajectories([_trajectory(2), _trajectory(4)], horizon=5)
    assert batch.observations.shape == (2, 6, 2)
    np.testing.assert_array_equal(batch.mask.sum(axis=1), [2, 4])
    np.testing.assert_array_equal(batch.rewards[0], [0, 1, 0, 0, 0])
    np.testing.assert_array_equal(batch.observations[0, 3:], 0.0)


def test_batch_rejects_mixed_versions_and_long_episodes():
    with pytest.raises(ValueError, match="mixes parameter versions"):
        types.Batch.from_trajectories([_trajectory(2, 0), _trajectory(2, 1)], horizon=5)
    with pytest.raises(ValueError, match="max_episode_steps"):
        types.Batch.from_trajectories([_trajectory(6)], horizon=5)


def test_reseed_environment_repeats_suite_initial_states():
    environment = workers.SuiteEnvironmentFactory("cartpole", "balance")(0)
    assert environment_loop.reseed_environment(environment, 7)
    first = flattening.flatten_observation(environment.reset().observation)
    environment.reset()
    assert environment_loop.reseed_environment(environment, 7)
    np.testing.assert_array_equal(flattening.flatten_observation(environment.reset().observation), first)


def test_episode_seeds_depend_on_iteration():
    a = environment_loop.episode_seeds(0, 0, 4)
    np.testing.assert_array_equal(a, environment_loop.episode_seeds(0, 0, 4))
    assert not np.array_equal(a, environment_loop.episode_seeds(0, 1, 4))
    with pytest.raises(ValueError, match="count"):
        environment_loop.episode_seeds(0, 0, 0)


def test_adder_records_terminal_discount():
    adder = types.TrajectoryAdder()
    adder.add_first(np.zeros(2))
    adder.add(np.ones(1), 1.0, 1.0, np.ones(2))
    adder.add(np.ones(1), 2.0, 0.0, np.ones(2))
    trajectory = adder.pop(version=3, episode_seed=9)
    assert trajectory.terminated and trajectory.length == 2 and trajectory.version == 3
    with pytest.raises(ValueError, match="add_first"):
        adder.add(np.ones(1), 1.0, 1.0, np.ones(2))
