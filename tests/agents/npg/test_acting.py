"""The NumPy actor against the Flax policy, and the episode-conditioner hook."""

import jax
import numpy as np
import pytest

from tdrl_suite.agents import flattening, interfaces, variable_utils, workers
from tdrl_suite.agents.npg import NPGActorFactory, dapg, networks as networks_lib, policy_forward


def _policy_variables(observation_size, action_size, seed=0):
    nets = networks_lib.make_networks(observation_size, action_size, last_layer_scale=1.0)
    params, _ = networks_lib.init_params(nets, jax.random.PRNGKey(seed))
    return nets, params


def random_policy_params(observation_size, action_size, rng, hidden=(64, 64)):
    """NumPy parameters in GaussianPolicy's layout, without compiling a JAX init."""
    layers, sizes = {}, (observation_size,) + hidden
    layers["input_mean"] = rng.normal(0, 1, observation_size).astype(np.float32)
    layers["input_std"] = rng.uniform(0.5, 2.0, observation_size).astype(np.float32)
    for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers[f"hidden_{i}"] = {
            "kernel": rng.normal(0, fan_in**-0.5, (fan_in, fan_out)).astype(np.float32),
            "bias": np.zeros(fan_out, np.float32),
        }
    layers["mean"] = {
        "kernel": rng.normal(0, hidden[-1] ** -0.5, (hidden[-1], action_size)).astype(np.float32),
        "bias": np.zeros(action_size, np.float32),
    }
    layers["log_std"] = np.full(action_size, -0.5, np.float32)
    return {"params": layers}


def test_numpy_forward_matches_flax():
    nets, params = _policy_variables(5, 3)
    observations = np.random.default_rng(0).normal(size=(4, 5)).astype(np.float32)
    # A non-identity input standardisation, as cloning sets it.
    params = dapg.standardize_inputs(params, 3.0 + 2.0 * observations)
    assert not np.allclose(params["params"]["input_std"], 1.0)
    mean, log_std = nets.policy.apply(params, observations)
    numpy_params = jax.tree.map(np.asarray, params)
    numpy_mean, numpy_log_std = policy_forward(numpy_params, observations)
    np.testing.assert_allclose(numpy_mean, mean, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(numpy_log_std, log_std)
    layout = jax.tree.map(np.shape, random_policy_params(5, 3, np.random.default_rng(0)))
    assert layout == jax.tree.map(np.shape, numpy_params)


class _CartStartConditioner(interfaces.EpisodeConditioner):
    """Features: the cart's initial position and a seeded draw; logs both."""

    feature_size = 2

    def __init__(self, environment):
        self._environment = environment

    def __call__(self, timestep, rng):
        cart = float(self._environment.physics.named.data.qpos["slider"][0])
        features = np.array([cart, rng.uniform()], np.float32)
        return features, {"features": features}


def _worker(conditioner_factory=None):
    environment_factory = workers.SuiteEnvironmentFactory("cartpole", "balance", time_limit=0.5)
    size = flattening.flat_observation_size(environment_factory(0).observation_spec())
    size += 0 if conditioner_factory is None else conditioner_factory.feature_size
    params = random_policy_params(size, 1, np.random.default_rng(0))
    source = variable_utils.StaticVariableSource({"policy": params, "version": 4})
    spec = workers.WorkerSpec(environment_factory, NPGActorFactory(), conditioner_factory)
    return workers.EpisodeWorker(spec, source)


def test_conditioner_features_are_appended_and_logged():
    worker = _worker(_CartStartConditioner)
    trajectory = worker.run_episode(3)
    assert trajectory.observations.shape == (51, 7) and trajectory.version == 4
    features = trajectory.extras["features"]
    np.testing.assert_array_equal(trajectory.observations[:, -2:], np.tile(features, (51, 1)))
    assert features[0] != 0.0  # Read from the physics after the episode's reset.


def test_episode_is_a_function_of_its_seed():
    worker = _worker()
    first = worker.run_episode(11)
    worker.run_episode(12)
    again = worker.run_episode(11)
    other = _worker().run_episode(11)
    for trajectory in (again, other):
        np.testing.assert_array_equal(trajectory.observations, first.observations)
        np.testing.assert_array_equal(trajectory.actions, first.actions)
    assert not np.array_equal(worker.run_episode(12).actions, first.actions)


def test_conditioner_with_wrong_feature_size_fails():
    class Wrong(_CartStartConditioner):
        feature_size = 3

    with pytest.raises(ValueError, match="feature_size 3"):
        _worker(Wrong).run_episode(0)
