"""The pieces of the NPG update against explicit computations and plain loops."""

import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree

from tdrl_suite.agents.npg import natural_gradient, networks as networks_lib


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
            fvp, flat, unravel = natural_gradient.make_fisher_vector_product(
                nets.policy, params, observations, weights, damping=0.0
            )
            fisher = jax.hessian(
                lambda f: natural_gradient.mean_kl(nets.policy, params, unravel(f), observations, weights)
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
    x, iterations, residual = natural_gradient.conjugate_gradient(lambda v: matrix @ v, b, 10, 1e-10)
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
    advantages = natural_gradient.generalized_advantages(rewards, values, mask, terminated, 0.9, 0.8)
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
    advantages = natural_gradient.generalized_advantages(
        rewards, values, mask, np.array(terminated), 0.995, 0.97
    )
    returns = natural_gradient.discounted_returns(rewards, mask, 0.995)
    for i, n in enumerate(lengths):
        expected = _plain_gae(rewards[i, :n], values[i, :n], values[i, n], terminated[i], 0.995, 0.97)
        np.testing.assert_allclose(advantages[i, :n], expected, rtol=1e-5, atol=1e-5)
        np.testing.assert_array_equal(advantages[i, n:], 0.0)
        plain = [sum(0.995**k * r for k, r in enumerate(rewards[i, t:n])) for t in range(n)]
        np.testing.assert_allclose(returns[i, :n], plain, rtol=1e-5, atol=1e-5)
