"""The NPG learner: the step it takes, its guards, and its checkpoints."""

import os

import jax
import numpy as np
import pytest
from jax.flatten_util import ravel_pytree

from tdrl_suite.agents import types
from tdrl_suite.agents.npg import NPGBuilder, NPGConfig


def random_batch(learner, rng, num=8, horizon=20, obs_dim=4, act_dim=2, version=0):
    trajectories = []
    for i in range(num):
        length = horizon if i % 2 else horizon // 2
        observations = rng.normal(size=(length + 1, obs_dim)).astype(np.float32)
        actions = rng.normal(size=(length, act_dim)).astype(np.float32)
        rewards = (actions[:, 0] + observations[:-1, 0]).astype(np.float32)  # Learnable signal.
        trajectories.append(
            types.Trajectory(observations, actions, rewards, i % 3 == 0, version, i, {})
        )
    return types.Batch.from_trajectories(trajectories, horizon)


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


def test_kl_per_action_dimension_steps_the_action_size_times_as_far_in_total_kl():
    """sb3-contrib's TRPO counts the Gaussian KL per action dimension; with the option, delta
    and the damping are per dimension too, so on a 2-D action the total KL doubles."""
    total = _learner(normalized_step_size=0.02, fvp_damping=0.0)
    per_dimension = _learner(normalized_step_size=0.02, fvp_damping=0.0, kl_per_action_dimension=True)
    kls = [learner.step(random_batch(learner, np.random.default_rng(0)))["quadratic_kl"]
           for learner in (total, per_dimension)]
    np.testing.assert_allclose(kls, [0.01, 0.02], rtol=1e-2)
    # The damping scales with the step: delta 0.02 and damping 0.1 per dimension are delta 0.04
    # and damping 0.2 in total.
    from tdrl_suite.agents.npg import builder
    update = builder.update_config(NPGConfig(normalized_step_size=0.02, fvp_damping=0.1,
                                             kl_per_action_dimension=True), action_size=2)
    assert (update.normalized_step_size, update.fvp_damping) == (0.04, 0.2)
    assert builder.update_config(NPGConfig(), action_size=2).normalized_step_size == NPGConfig().normalized_step_size


def test_exploding_update_is_rejected_and_params_unchanged(caplog):
    learner = _learner(max_kl_factor=1e-3)
    before = ravel_pytree(learner.get_variables(["policy"])[0])[0]
    metrics = learner.step(random_batch(learner, np.random.default_rng(0)))
    assert not metrics["policy_accepted"]
    np.testing.assert_array_equal(ravel_pytree(learner.get_variables(["policy"])[0])[0], before)
    assert "rejected" in caplog.text
    assert learner.version == 1


def test_line_search_shrinks_a_step_that_the_kl_limit_rejects_whole():
    """The full step's KL (~delta / 2) exceeds a limit of 0.2 delta: mjrl's NPG refuses it,
    the line search takes the largest shrunk step within the limit whose surrogate improves."""
    batch = random_batch(_learner(), np.random.default_rng(0))
    whole = _learner(normalized_step_size=0.05, max_kl_factor=0.2).step(batch)
    assert not whole["policy_accepted"] and whole["step_fraction"] == 0
    searched = _learner(normalized_step_size=0.05, max_kl_factor=0.2, line_search_steps=10)
    before = ravel_pytree(searched.get_variables(["policy"])[0])[0]
    metrics = searched.step(batch)
    assert metrics["policy_accepted"] and metrics["surrogate_gain"] > 0
    assert metrics["kl"] <= 0.2 * 0.05
    fractions = 0.8 ** np.arange(10)
    assert metrics["step_fraction"] < 1
    np.testing.assert_allclose(fractions[np.argmin(abs(fractions - metrics["step_fraction"]))],
                               metrics["step_fraction"], rtol=1e-6)
    # The largest passing fraction: one shrink more than the KL's quadratic scaling allows.
    assert metrics["step_fraction"] / 0.8 > np.sqrt(0.2 * 0.05 / whole["kl"]) * 0.8
    after = ravel_pytree(searched.get_variables(["policy"])[0])[0]
    assert not np.array_equal(before, after)


@pytest.mark.slow  # ~17 s: two more compilations of the update.
def test_line_search_shrinks_an_overshooting_step_until_the_surrogate_improves():
    """A step of delta 100 overshoots: its sampled surrogate falls, yet with no KL limit to
    speak of mjrl's NPG takes it; the line search shrinks it to one that improves."""
    batch = random_batch(_learner(), np.random.default_rng(0))
    whole = _learner(normalized_step_size=100.0, max_kl_factor=1e9).step(batch)
    assert whole["policy_accepted"] and whole["surrogate_gain"] < 0
    searched = _learner(normalized_step_size=100.0, max_kl_factor=1e9, line_search_steps=30)
    metrics = searched.step(batch)
    assert metrics["policy_accepted"] and metrics["surrogate_gain"] > 0
    assert metrics["step_fraction"] < 1 and metrics["kl"] < whole["kl"]


def test_line_search_refuses_when_no_shrunk_step_passes():
    learner = _learner(max_kl_factor=1e-6, line_search_steps=3)
    before = ravel_pytree(learner.get_variables(["policy"])[0])[0]
    metrics = learner.step(random_batch(learner, np.random.default_rng(0)))
    assert not metrics["policy_accepted"] and metrics["step_fraction"] == 0
    np.testing.assert_array_equal(ravel_pytree(learner.get_variables(["policy"])[0])[0], before)


def test_lambda_returns_are_monte_carlo_returns_at_lambda_one_on_terminated_episodes():
    """GAE with lambda 1 telescopes to the Monte-Carlo return minus the value; at 0.5 not."""
    from tdrl_suite.agents.npg.natural_gradient import (
        discounted_returns, generalized_advantages, lambda_returns)

    rng = np.random.default_rng(0)
    rewards, values = rng.normal(size=(3, 6)), rng.normal(size=(3, 7))
    mask = np.ones((3, 6)).astype(np.float32)
    mask[1, 4:] = 0.0
    terminated = np.ones(3, np.float32)

    def targets(gae_lambda):
        advantages = generalized_advantages(rewards, values, mask, terminated, 0.9, gae_lambda)
        return lambda_returns(advantages, values, mask)

    np.testing.assert_allclose(targets(1.0), discounted_returns(rewards, mask, 0.9), atol=1e-5)
    assert np.abs(targets(0.5) - discounted_returns(rewards, mask, 0.9)).max() > 1e-2


def test_value_targets_option_changes_what_the_value_function_fits():
    batch = random_batch(_learner(), np.random.default_rng(0))
    fitted = []
    for targets in ("monte_carlo", "lambda_return"):
        learner = _learner(value_targets=targets)
        learner.step(batch)
        fitted.append(ravel_pytree(learner.get_variables(["value"])[0])[0])
    assert np.abs(fitted[0] - fitted[1]).max() > 1e-3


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


def test_restore_reads_a_checkpoint_from_before_observation_statistics(tmp_path):
    """Checkpoints written before ``LearnerState.observation_statistics`` existed (e.g. the
    results' runs at commit bb9aeb0) restore, and the learner goes on as the saved one."""
    import flax.serialization

    learner = _learner()
    learner.step(random_batch(learner, np.random.default_rng(0)))
    payload = flax.serialization.to_state_dict({"state": learner.state, "version": learner.version})
    del payload["state"]["observation_statistics"]
    path = tmp_path / "old.ckpt"
    path.write_bytes(flax.serialization.msgpack_serialize(payload))
    restored = _learner()
    restored.restore(str(path))
    assert restored.version == 1
    np.testing.assert_array_equal(ravel_pytree(restored.state.policy_params)[0],
                                  ravel_pytree(learner.state.policy_params)[0])
    batch = random_batch(learner, np.random.default_rng(1), version=1)
    assert learner.step(batch)["kl"] == restored.step(batch)["kl"]


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="discount"):
        NPGConfig(discount=1.5)
    with pytest.raises(ValueError, match="num_trajectories"):
        NPGConfig(num_trajectories=0)
    with pytest.raises(ValueError, match="line_search_shrink"):
        NPGConfig(line_search_shrink=1.0)
    with pytest.raises(ValueError, match="line_search_steps"):
        NPGConfig(line_search_steps=-1)
    with pytest.raises(ValueError, match="monte_carlo, lambda_return"):
        NPGConfig(value_targets="td")


def test_update_is_the_natural_gradient_step_of_an_explicit_fisher_in_float64():
    """The learner's step equals sqrt(delta / g'x) x with x = (F + damping I)^-1 g, where g
    (the importance-weighted surrogate's gradient on whitened GAE advantages) and the
    mean-KL Fisher F are built here explicitly, in float64, for a tiny network. A plain
    gradient, unwhitened advantages or a wrong Fisher would each miss it."""
    import jax.numpy as jnp

    from tdrl_suite.agents.npg import networks as networks_lib
    from tdrl_suite.agents.npg.natural_gradient import generalized_advantages

    config = NPGConfig(max_episode_steps=20, policy_hidden_sizes=(5,), value_hidden_sizes=(5,),
                       fvp_damping=1e-2, cg_iterations=200, cg_residual_tolerance=1e-30,
                       normalized_step_size=1e-3, init_log_std=-0.5)
    builder = NPGBuilder(config)
    networks = builder.make_networks(4, 2)
    learner = builder.make_learner(networks, seed=0)
    policy_params, value_params = learner.get_variables(["policy", "value"])
    batch = random_batch(learner, np.random.default_rng(1))
    metrics = learner.step(batch)
    assert metrics["policy_accepted"] and metrics["surrogate_gain"] > 0

    with jax.enable_x64():
        to64 = lambda tree: jax.tree.map(lambda x: jnp.asarray(x, jnp.float64), tree)  # noqa: E731
        flat, unravel = ravel_pytree(to64(policy_params))
        observations = jnp.asarray(batch.observations, jnp.float64)
        mask = jnp.asarray(batch.mask, jnp.float64)
        values = networks.value.apply(to64(value_params), networks_lib.value_features(
            observations, config.max_episode_steps, config.observation_clip))
        advantages = generalized_advantages(jnp.asarray(batch.rewards, jnp.float64), values, mask,
                                            jnp.asarray(batch.terminated, jnp.float64),
                                            config.discount, config.gae_lambda)
        total = mask.sum()
        mean = (mask * advantages).sum() / total
        std = jnp.sqrt((mask * (advantages - mean) ** 2).sum() / total)
        advantages = (mask * (advantages - mean) / (std + 1e-6)).reshape(-1)
        states = observations[:, :-1].reshape(-1, 4)
        actions = jnp.asarray(batch.actions, jnp.float64).reshape(-1, 2)
        weights = mask.reshape(-1)

        def log_prob(theta):
            action_mean, log_std = networks.policy.apply(unravel(theta), states)
            return networks_lib.gaussian_log_prob(action_mean, log_std, actions)

        # d/dtheta of sum w * exp(log pi - log pi_old) * A at theta_old is sum w * A * dlog pi.
        gradient = jax.grad(lambda theta: jnp.sum(weights * advantages * log_prob(theta)))(flat) / total
        # The Fisher of the mean KL: per step, J_mu' diag(1/sigma^2) J_mu + 2 J_s' J_s.
        mean_jacobian = jax.jacfwd(lambda theta: networks.policy.apply(unravel(theta), states)[0])(flat)
        log_std_jacobian = jax.jacfwd(lambda theta: networks.policy.apply(unravel(theta), states)[1])(flat)
        inverse_variance = jnp.exp(-2 * unravel(flat)["params"]["log_std"])
        fisher = (jnp.einsum("n,nap,a,naq->pq", weights, mean_jacobian, inverse_variance, mean_jacobian)
                  + 2 * total * log_std_jacobian.T @ log_std_jacobian) / total
        direction = jnp.linalg.solve(fisher + config.fvp_damping * jnp.eye(len(flat)), gradient)
        expected = np.sqrt(config.normalized_step_size / (gradient @ direction)) * direction

        step = ravel_pytree(learner.get_variables(["policy"])[0])[0] - ravel_pytree(policy_params)[0]
        # Measured: equal to 5e-7 of the largest component (the learner works in float32).
        np.testing.assert_allclose(np.asarray(step), np.asarray(expected), rtol=0, atol=1e-4 * np.abs(expected).max())
        # Not the plain gradient: its direction differs from the natural one here.
        cosine = float(gradient @ direction / (jnp.linalg.norm(gradient) * jnp.linalg.norm(direction)))
        assert cosine < 0.95, cosine  # Measured: 0.43.


def test_value_inputs_follow_the_time_feature_and_clip_settings():
    """With value_time_features=False the value function reads the observation alone (its
    first layer has one input per observation entry) and, with observation_clip=inf,
    unclipped: it then fits targets that a clip hides."""
    from tdrl_suite.agents.npg import networks as networks_lib

    observations = np.array([[[-30.0, 0.5], [20.0, 1.0]]], np.float32)
    np.testing.assert_array_equal(networks_lib.value_features(observations, 2, np.inf, False), observations)
    with_time = networks_lib.value_features(observations, 2, 10.0)
    np.testing.assert_array_equal(with_time[0, :, :2], [[-10.0, 0.5], [10.0, 1.0]])
    np.testing.assert_allclose(with_time[0, 1, 2:], [0.5, 0.25, 0.125])

    # One reward per step, the observation's first entry: beyond +-1 often, so that with
    # observation_clip=1 the fit leaves 0.18 of the targets' variance (measured), 0.01 unclipped.
    learner = _learner(value_time_features=False, observation_clip=np.inf, value_epochs=200,
                       scale_value_targets=False, discount=0.0)
    (value_params,) = learner.get_variables(["value"])
    assert value_params["params"]["hidden_0"]["kernel"].shape[0] == 4
    rng = np.random.default_rng(0)
    trajectories = []
    for i in range(4):
        observations = rng.normal(size=(21, 4)).astype(np.float32) * np.float32(3.0)
        trajectories.append(types.Trajectory(observations, np.zeros((20, 2), np.float32),
                                             observations[:-1, 0].copy(), True, 0, i, {}))
    metrics = learner.step(types.Batch.from_trajectories(trajectories, 20))
    assert metrics["value_loss_after"] < 0.05 * metrics["value_loss_before"], metrics
    (default_value_params,) = _learner().get_variables(["value"])
    assert default_value_params["params"]["hidden_0"]["kernel"].shape[0] == 4 + 3


def test_rescaling_the_value_output_keeps_its_predictions_and_sets_the_return_scale():
    from tdrl_suite.agents.npg import learning, networks as networks_lib

    learner = _learner()
    (value_params,) = learner.get_variables(["value"])
    value = learner._networks.value  # pylint: disable=protected-access
    features = np.random.default_rng(0).normal(size=(50, networks_lib.value_feature_size(4)))
    targets = np.random.default_rng(1).normal(300.0, 50.0, size=50)
    weights = np.ones(50)
    rescaled = learning.rescale_value_output(value_params, targets, weights)
    np.testing.assert_allclose(value.apply(rescaled, features), value.apply(value_params, features),
                               rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(rescaled["params"]["return_scale"], np.sqrt(np.mean(targets**2)), rtol=1e-5)
    unchanged = learning.rescale_value_output(value_params, np.zeros(50), weights)
    assert unchanged["params"]["return_scale"] == value_params["params"]["return_scale"]


def test_value_fit_with_scaled_targets_learns_returns_of_hundreds():
    """Returns of hundreds (the Relocate tasks') are fitted as well, relative to their size,
    as returns of one (measured: 6.8 with and 11.1 without the scaling, in units of the reward
    squared); without the scaling the output layer is still far from them after 5 updates."""
    reward_scale = 300.0
    losses = {}
    for scaled in (True, False):
        learner = _learner(scale_value_targets=scaled, normalized_step_size=1e-6, value_epochs=100)
        rng = np.random.default_rng(0)
        for _ in range(5):
            batch = random_batch(learner, rng, version=learner.version)
            # A constant reward: returns-to-go reward_scale * (steps left), a function of t.
            batch = batch._replace(rewards=reward_scale * np.ones_like(batch.rewards) * batch.mask)
            metrics = learner.step(batch)
        losses[scaled] = metrics["value_loss_after"] / reward_scale**2
    # Measured (loss / reward_scale^2): 7.5 scaled, 97 raw.
    assert losses[True] < 0.2 * losses[False] and losses[True] < 10, losses


def test_observation_statistics_merge_equals_the_moments_of_all_rows_seen():
    from tdrl_suite.agents.npg import learning

    rng = np.random.default_rng(0)
    chunks = [rng.normal(loc, scale, size=(n, 3)) for loc, scale, n in ((0, 1, 40), (5, 3, 25), (-2, 0.5, 60))]
    weights = [rng.random(len(chunk)) < 0.7 for chunk in chunks]  # Padding rows must not count.
    statistics = learning.ObservationStatistics(np.zeros(()), np.zeros(3), np.ones(3))
    for chunk, weight in zip(chunks, weights):
        statistics = learning.merge_observation_statistics(statistics, chunk, weight.astype(float))
    seen = np.concatenate([chunk[weight] for chunk, weight in zip(chunks, weights)])
    assert statistics.count == len(seen)
    np.testing.assert_allclose(statistics.mean, seen.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(statistics.variance, seen.var(axis=0), rtol=1e-4)


def test_restandardizing_the_policy_inputs_keeps_its_outputs():
    from tdrl_suite.agents.npg import learning

    learner = _learner()
    (policy_params,) = learner.get_variables(["policy"])
    policy = learner._networks.policy  # pylint: disable=protected-access
    observations = np.random.default_rng(0).normal(3.0, 4.0, size=(50, 4)).astype(np.float32)
    once = learning.restandardize_policy_inputs(policy_params, np.full(4, 2.0), np.full(4, 5.0))
    twice = learning.restandardize_policy_inputs(once, np.array([3.0, -1, 0, 1]), np.array([4.0, 0.5, 1, 2]))
    for params in (once, twice):
        np.testing.assert_allclose(policy.apply(params, observations)[0],
                                   policy.apply(policy_params, observations)[0], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(twice["params"]["input_std"], [4.0, 0.5, 1, 2])
    linear = NPGBuilder(NPGConfig(max_episode_steps=20, policy_hidden_sizes=()))
    linear_learner = linear.make_learner(linear.make_networks(4, 2), seed=0)
    (linear_params,) = linear_learner.get_variables(["policy"])
    moved = learning.restandardize_policy_inputs(linear_params, np.full(4, 2.0), np.full(4, 5.0))
    np.testing.assert_allclose(linear_learner._networks.policy.apply(moved, observations)[0],  # pylint: disable=protected-access
                               linear_learner._networks.policy.apply(linear_params, observations)[0],  # pylint: disable=protected-access
                               rtol=1e-4, atol=1e-5)


def test_normalize_observations_standardizes_the_policy_inputs_before_its_step():
    """The policy's input standardisation follows the on-policy observations seen so far; the
    update's KL stays the step's (the re-expression itself moves no output)."""
    learner = _learner(normalize_observations=True, normalized_step_size=0.05)
    fixed = _learner(normalized_step_size=0.05)
    rng = np.random.default_rng(0)
    batch = random_batch(learner, rng)
    batch = batch._replace(observations=(batch.observations * 3.0 + 7.0).astype(np.float32))
    metrics = learner.step(batch)
    assert metrics["policy_accepted"]
    np.testing.assert_allclose(metrics["kl"], 0.025, rtol=0.2)
    (policy_params,) = learner.get_variables(["policy"])
    valid = batch.observations[:, :-1][batch.mask > 0]
    np.testing.assert_allclose(policy_params["params"]["input_mean"], valid.mean(axis=0), rtol=1e-4)
    np.testing.assert_allclose(policy_params["params"]["input_std"], valid.std(axis=0), rtol=1e-3)
    fixed.step(batch)
    (fixed_params,) = fixed.get_variables(["policy"])
    np.testing.assert_array_equal(fixed_params["params"]["input_mean"], np.zeros(4))


def test_normalize_observations_lets_the_value_function_read_observations_far_off_zero():
    """Observations offset by 1000 all clip to the same value features, so the value fit
    cannot follow a reward that depends on them; standardised, it can (discount 0: the
    value is the reward itself)."""
    losses = {}
    for normalize in (True, False):
        learner = _learner(normalize_observations=normalize, normalized_step_size=1e-6,
                           value_epochs=50, discount=0.0, value_targets="lambda_return")
        rng = np.random.default_rng(0)
        for _ in range(3):
            batch = random_batch(learner, rng, version=learner.version)
            rewards = 3.0 * batch.observations[:, :-1, 0] * batch.mask
            batch = batch._replace(observations=(batch.observations + 1000.0).astype(np.float32),
                                   rewards=rewards.astype(np.float32))
            metrics = learner.step(batch)
        losses[normalize] = metrics["value_loss_after"]
    assert losses[True] < 0.2 * losses[False], losses
