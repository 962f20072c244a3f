"""The pose transformer's structure, shapes, limits, masks and permutation behaviour."""

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tdrl_suite.models.pose_transformer import (
    AttentionBlock, PoseTransformer, PoseTransformerConfig, affordance_features, affordance_stats,
    token_attention)
from tdrl_suite.tasks.joints import FINGER_JOINT_RANGES

CONFIG = PoseTransformerConfig(num_heads=4, ff_dim=32)


def _inputs(seed, batch=3):
    rng = np.random.default_rng(seed)
    affordances = rng.normal(size=(batch, 5, 6)).astype(np.float32)
    low, high = FINGER_JOINT_RANGES[:, 0], FINGER_JOINT_RANGES[:, 1]
    poses = rng.uniform(low, high, (batch, 4, 22)).astype(np.float32)
    return affordances, poses


@pytest.fixture(scope="module")
def model_and_variables():
    model = PoseTransformer(CONFIG)
    variables = jax.jit(model.init)(jax.random.PRNGKey(0), *_inputs(0, batch=1))
    # Random, non-trivial stats so the input scaling is exercised, and a random read-out
    # (it starts at zero: the residual model's untrained output is the mean reference pose).
    params = dict(variables["params"])
    kernel = params["readout"]["kernel"]
    params["readout"] = dict(params["readout"], kernel=jax.random.normal(jax.random.PRNGKey(1), kernel.shape))
    variables = {"params": params, "stats": {"affordance_mean": jnp.full(7, 0.3),
                                             "affordance_std": jnp.full(7, 2.0)}}
    return jax.jit(model.apply), variables


@pytest.mark.slow  # ~21 s.
def test_untrained_residual_model_predicts_the_mean_reference_pose():
    model = PoseTransformer(CONFIG)
    affordances, poses = _inputs(9)
    variables = jax.jit(model.init)(jax.random.PRNGKey(0), affordances, poses)
    np.testing.assert_allclose(model.apply(variables, affordances, poses), poses.mean(axis=1), atol=1e-5)
    plain = PoseTransformer(PoseTransformerConfig(num_heads=4, ff_dim=32, residual=False))
    plain_variables = jax.jit(plain.init)(jax.random.PRNGKey(0), affordances, poses)
    assert np.abs(plain.apply(plain_variables, affordances, poses) - poses.mean(axis=1)).max() > 0.05


def test_shapes_heads_and_concatenating_residuals(model_and_variables):
    apply, variables = model_and_variables
    assert apply(variables, *_inputs(1, batch=7)).shape == (7, 22)
    params = variables["params"]
    d_model = CONFIG.d_model
    # Affordance tokens: x, y, z, roll, pitch, cos 2 yaw, sin 2 yaw and the target indicator.
    for block, token_dim in (("affordance_encoder", 7 + 1), ("pose_encoder", 22), ("decoder", d_model)):
        attention = params[block]["MultiHeadDotProductAttention_0"]
        # d_k = d_v = d_model / h = 4 per head.
        assert attention["query"]["kernel"].shape == (token_dim, CONFIG.num_heads, 4)
        assert attention["value"]["kernel"].shape[-2:] == (CONFIG.num_heads, 4)
        # The residual concatenates the block's input tokens to the attention output.
        assert params[block]["LayerNorm_0"]["scale"].shape == (d_model + token_dim,)
        assert params[block]["Dense_0"]["kernel"].shape == (d_model + token_dim, CONFIG.ff_dim)
    assert params["decoder"]["MultiHeadDotProductAttention_0"]["key"]["kernel"].shape[0] == d_model


def test_output_within_joint_limits(model_and_variables):
    apply, variables = model_and_variables
    affordances, poses = _inputs(2, batch=64)
    pose = np.asarray(apply(variables, affordances * 1e3, poses))
    assert np.all(pose >= FINGER_JOINT_RANGES[:, 0]) and np.all(pose <= FINGER_JOINT_RANGES[:, 1])
    assert np.ptp(pose, axis=0).min() > 0  # Not pinned to one value.


def test_token_attention_equals_flax_dot_product_attention():
    keys = jax.random.split(jax.random.PRNGKey(3), 3)
    query, key, value = (jax.random.normal(k, (2, t, 3, 4)) for k, t in zip(keys, (4, 5, 5)))
    mask = jnp.ones((2, 1, 4, 5), bool).at[:, :, :, 2].set(False)
    np.testing.assert_allclose(jax.jit(token_attention)(query, key, value, mask=mask),
                               jax.jit(nn.dot_product_attention)(query, key, value, mask=mask),
                               atol=1e-5)


def test_encoder_block_is_permutation_equivariant():
    block = AttentionBlock(CONFIG)
    tokens = jax.random.normal(jax.random.PRNGKey(4), (2, 5, 6))
    variables = jax.jit(block.init)(jax.random.PRNGKey(5), tokens)
    apply = jax.jit(block.apply)
    permutation = np.array([3, 0, 4, 1, 2])
    np.testing.assert_allclose(apply(variables, tokens[:, permutation]),
                               apply(variables, tokens)[:, permutation], atol=1e-5)


def test_invariances_and_dependence_on_the_first_affordance(model_and_variables):
    apply, variables = model_and_variables
    affordances, poses = _inputs(6)
    pose = apply(variables, affordances, poses)
    # Invariant to the order of the reference poses and of affordances 2..5.
    np.testing.assert_allclose(apply(variables, affordances, poses[:, [2, 0, 3, 1]]), pose, atol=1e-5)
    np.testing.assert_allclose(apply(variables, affordances[:, [0, 3, 1, 4, 2]], poses), pose,
                               atol=1e-5)
    # The first affordance is the target: swapping it with another changes the pose.
    swapped = apply(variables, affordances[:, [1, 0, 2, 3, 4]], poses)
    assert np.abs(np.asarray(swapped - pose)).max() > 1e-3


def test_masked_tokens_do_not_affect_the_pose(model_and_variables):
    apply, variables = model_and_variables
    affordances, poses = _inputs(7)
    affordance_mask = np.array([[1, 1, 0, 1, 0]] * 3, bool)
    pose_mask = np.array([[1, 0, 1, 1]] * 3, bool)
    pose = apply(variables, affordances, poses, affordance_mask, pose_mask)
    other_affordances, other_poses = _inputs(8)
    affordances[:, [2, 4]] = other_affordances[:, [2, 4]]
    poses[:, 1] = other_poses[:, 1]
    np.testing.assert_allclose(apply(variables, affordances, poses, affordance_mask, pose_mask),
                               pose, atol=1e-5)
    # Masks are not a no-op: unmasked, the changed tokens change the pose.
    assert np.abs(np.asarray(apply(variables, affordances, poses) - pose)).max() > 1e-3


@pytest.mark.parametrize("yaw_encoding", ["linear", "periodic"])
def test_affordance_std_is_floored_for_constant_dimensions(yaw_encoding):
    affordances = np.random.default_rng(9).normal(size=(100, 5, 6))
    affordances[..., 3:5] = 0.0  # Roll and pitch never vary, as in the shipped library v1.
    std = np.asarray(affordance_stats(affordances, yaw_encoding)["affordance_std"])
    features = affordance_features(affordances.reshape(-1, 6), yaw_encoding)
    assert std.shape == (features.shape[1],)
    np.testing.assert_allclose(std[3:5], 0.1)
    varying = [0, 1, 2] + list(range(5, features.shape[1]))
    np.testing.assert_allclose(std[varying], features.std(0)[varying], rtol=1e-5)


def test_periodic_features_make_yaws_a_half_turn_apart_one_input():
    rng = np.random.default_rng(3)
    affordances = rng.normal(size=(50, 6))
    turned = affordances.copy()
    turned[:, 5] += np.pi * rng.choice([-1, 1], 50)
    np.testing.assert_allclose(affordance_features(turned, "periodic"),
                               affordance_features(affordances, "periodic"), atol=1e-12)
    # A quarter turn is a different grasp axis: cos 2 yaw changes sign.
    quarter = affordances.copy()
    quarter[:, 5] += np.pi / 2
    np.testing.assert_allclose(affordance_features(quarter, "periodic")[:, 5],
                               -affordance_features(affordances, "periodic")[:, 5], atol=1e-12)
    np.testing.assert_array_equal(affordance_features(affordances, "linear"), affordances)
    assert affordance_features(affordances, "periodic").dtype == np.float64
    with pytest.raises(ValueError, match="yaw_encoding must be one of"):
        affordance_features(affordances, "circular")
    with pytest.raises(ValueError, match="yaw_encoding must be one of"):
        PoseTransformerConfig(yaw_encoding="circular")


def test_the_network_reads_yaws_a_half_turn_apart_as_one_grasp(model_and_variables):
    apply, variables = model_and_variables
    affordances, poses = _inputs(5)
    affordances[:, 0, 5] = np.float32(np.pi / 2 - 0.01)
    turned = affordances.copy()
    turned[:, 0, 5] -= np.float32(np.pi)  # -pi/2 - 0.01: just past the other end.
    np.testing.assert_allclose(apply(variables, turned, poses), apply(variables, affordances, poses),
                               atol=1e-5)
    # ... where the linear encoding puts them at opposite ends.
    linear = PoseTransformer(PoseTransformerConfig(num_heads=4, ff_dim=32, yaw_encoding="linear"))
    linear_variables = jax.jit(linear.init)(jax.random.PRNGKey(0), affordances, poses)
    params = dict(linear_variables["params"])
    params["readout"] = dict(params["readout"], kernel=jax.random.normal(
        jax.random.PRNGKey(1), params["readout"]["kernel"].shape))
    linear_variables = {"params": params, "stats": linear_variables["stats"]}
    assert np.abs(np.asarray(linear.apply(linear_variables, turned, poses)
                             - linear.apply(linear_variables, affordances, poses))).max() > 1e-3
