"""The NPG update's pieces against explicit computations, and the learner's guards."""

import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.flatten_util import ravel_pytree

from tdrl_suite.agents import core
from tdrl_suite.agents.npg import NPGBuilder, NPGConfig, learning, networks as networks_lib


def test_fisher_vector_product_equals_explicit_fisher():
    with jax.enable_x64(True):
        nets = networks_lib.make_networks(3, 2, policy_hidden_sizes=(4,), last_layer_scale=1.0)
        params, _ = networks_lib.init_params(nets, jax.random.PRNGKey(0))
        params = jax.tree.map(lambda x: jnp.asarray(x, jnp.float64), params)
        params["params"]["log_std"] = jnp.array([-0.3, 0.2])
        observations = jax.random.normal(jax.random.PRNGKey(1), (7, 3), jnp.float64)
        weights = jnp.array([1.0, 1, 1, 1, 1, 0, 0])
        vectors = jax.random.normal(jax.random.PRNGKey(10), (3, ravel_pytree(params)[0].size))

        @jax.jit
        def products(params, vectors):
            fvp, flat, unravel = learning.make_fisher_vector_product(
                nets.policy, params, observations, weights, damping=0.0
            )
            fisher = jax.hessian(
                lambda f: learning.mean_kl(nets.policy, params, unravel(f), observations, weights)
            )(flat)
            return jax.vmap(fvp)(vectors), vectors @ fisher.T

        implicit, explicit = products(params, vectors.astype(jnp.float64))
        assert implicit.dtype == jnp.float64
        np.testing.assert_allclose(implicit, explicit, rtol=1e-4, atol=1e-10)


def test_conjugate_gradient_solves_spd_system():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(6, 6)).astype(np.float32)
    matrix = jnp.asarray(a @ a.T + 6 * np.eye(6, dtype=np.float32))
    b = jnp.asarray(rng.normal(size=6).astype(np.float32))
    x, iterations, residual = learning.conjugate_gradient(lambda v: matrix @ v, b, 10, 1e-10)
    np.testing.assert_allclose(x, np.linalg.solve(matrix, b), rtol=1e-4, atol=1e-5)
    assert int(iterations) <= 10 and float(residual) < 1e-6


def _plain_gae(rewards, values, bootstrap, terminated, discount, lam):
    advantages = np.zeros(len(rewards))
    next_value = 0.0 if terminated else bootstrap
    running = 0.0
    for t in reversed(range(len(rewards))):
        delta = rewards[t] + discount * next_value - values[t]
        running = delta + discount * lam * running
        advantages[t] = running
        next_value = values[t]
    return advantages


def test_gae_matches_hand_computed_example():
    rewards = jnp.array([[1.0, 2.0, 3.0, 0.0, 0.0]] * 2)
    values = jnp.array([[0.5, 1.0, 1.5, 2.0, 9.0, 9.0]] * 2)
    mask = jnp.array([[1.0, 1, 1, 0, 0]] * 2)
    terminated = jnp.array([0.0, 1.0])
    advantages = learning.generalized_advantages(rewards, values, mask, terminated, 0.9, 0.8)
    # delta = (1.4, 2.35, 3.3) bootstrapped; the last is 1.5 when terminated.
    np.testing.assert_allclose(advantages[0], [4.80272, 4.726, 3.3, 0, 0], rtol=1e-6)
    np.testing.assert_allclose(advantages[1], [3.8696, 3.43, 1.5, 0, 0], rtol=1e-6)


def test_gae_and_returns_match_plain_loops():
    rng = np.random.default_rng(0)
    horizon, lengths, terminated = 12, [12, 5, 1, 9], [0.0, 1.0, 0.0, 1.0]
    rewards = rng.normal(size=(4, horizon)).astype(np.float32)
    values = rng.normal(size=(4, horizon + 1)).astype(np.float32)
    mask = (np.arange(horizon)[None] < np.array(lengths)[:, None]).astype(np.float32)
    rewards *= mask
    advantages = learning.generalized_advantages(
        rewards, values, mask, np.array(terminated), 0.995, 0.97
    )
    returns = learning.discounted_returns(rewards, mask, 0.995)
    for i, n in enumerate(lengths):
        expected = _plain_gae(rewards[i, :n], values[i, :n], values[i, n], terminated[i], 0.995, 0.97)
        np.testing.assert_allclose(advantages[i, :n], expected, rtol=1e-5, atol=1e-5)
        np.testing.assert_array_equal(advantages[i, n:], 0.0)
        plain = [sum(0.995**k * r for k, r in enumerate(rewards[i, t:n])) for t in range(n)]
        np.testing.assert_allclose(returns[i, :n], plain, rtol=1e-5, atol=1e-5)


def random_batch(learner, rng, num=8, horizon=20, obs_dim=4, act_dim=2, version=0):
    trajectories = []
    for i in range(num):
        length = horizon if i % 2 else horizon // 2
        observations = rng.normal(size=(length + 1, obs_dim)).astype(np.float32)
        actions = rng.normal(size=(length, act_dim)).astype(np.float32)
        rewards = (actions[:, 0] + observations[:-1, 0]).astype(np.float32)  # Learnable signal.
        trajectories.append(
            core.Trajectory(observations, actions, rewards, i % 3 == 0, version, i, {})
        )
    return core.Batch.from_trajectories(trajectories, horizon)


def _learner(**overrides):
    config = NPGConfig(max_episode_steps=20, **overrides)
    builder = NPGBuilder(config)
    return builder.make_learner(builder.make_networks(4, 2), seed=0)


def test_update_kl_matches_quadratic_model():
    learner = _learner(normalized_step_size=0.05)
    metrics = learner.step(random_batch(learner, np.random.default_rng(0)))
    assert metrics["policy_accepted"]
    # sqrt(delta / g'x) x makes the quadratic model 1/2 s'Fs delta / 2 (exactly, but for damping).
    np.testing.assert_allclose(metrics["quadratic_kl"], 0.025, rtol=1e-2)
    np.testing.assert_allclose(metrics["kl"], 0.025, rtol=0.2)
    assert metrics["value_loss_after"] < metrics["value_loss_before"]


def test_exploding_update_is_rejected_and_params_unchanged(caplog):
    learner = _learner(max_kl_factor=1e-3)
    before = ravel_pytree(learner.get_variables(["policy"])[0])[0]
    metrics = learner.step(random_batch(learner, np.random.default_rng(0)))
    assert not metrics["policy_accepted"]
    np.testing.assert_array_equal(ravel_pytree(learner.get_variables(["policy"])[0])[0], before)
    assert "rejected" in caplog.text
    assert learner.version == 1


def test_non_finite_batch_is_rejected():
    learner = _learner()
    policy, value = learner.get_variables(["policy", "value"])
    batch = random_batch(learner, np.random.default_rng(0))
    batch.rewards[0, 0] = np.nan
    metrics = learner.step(batch)
    assert not metrics["policy_accepted"] and not metrics["value_accepted"]
    new_policy, new_value = learner.get_variables(["policy", "value"])
    np.testing.assert_array_equal(ravel_pytree(new_policy)[0], ravel_pytree(policy)[0])
    np.testing.assert_array_equal(ravel_pytree(new_value)[0], ravel_pytree(value)[0])


def test_learner_rejects_off_policy_batch_and_unknown_variables():
    learner = _learner()
    with pytest.raises(ValueError, match="off-policy"):
        learner.step(random_batch(learner, np.random.default_rng(0), version=3))
    with pytest.raises(ValueError, match="valid names"):
        learner.get_variables(["critic"])


def test_save_restore_round_trip(tmp_path):
    learner = _learner()
    learner.step(random_batch(learner, np.random.default_rng(0)))
    path = str(tmp_path / "npg.ckpt")
    learner.save(path)
    assert os.listdir(tmp_path) == ["npg.ckpt"]  # The temporary file was renamed.
    other = NPGBuilder(NPGConfig(max_episode_steps=20))
    restored = other.make_learner(other.make_networks(4, 2), seed=1)
    restored.restore(path)
    assert restored.version == 1
    for a, b in zip(
        jax.tree.leaves(learner.state), jax.tree.leaves(restored.state), strict=True
    ):
        np.testing.assert_array_equal(a, b)
    # Both continue identically.
    batch = random_batch(learner, np.random.default_rng(1), version=1)
    assert learner.step(batch)["kl"] == restored.step(batch)["kl"]


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="discount"):
        NPGConfig(discount=1.5)
    with pytest.raises(ValueError, match="num_trajectories"):
        NPGConfig(num_trajectories=0)
