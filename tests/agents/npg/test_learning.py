"""The NPG learner: the step it takes, its guards, and its checkpoints."""

import os

import jax
import numpy as np
import pytest
from jax.flatten_util import ravel_pytree

from tdrl_suite.agents import core
from tdrl_suite.agents.npg import NPGBuilder, NPGConfig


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
