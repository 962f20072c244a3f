"""NPG networks' initialisations."""

import jax
import numpy as np
import pytest

from tdrl_suite.agents.npg import NPGBuilder, NPGConfig, networks as networks_lib


def test_orthogonal_init_has_sb3_gains_and_lecun_stays_the_default():
    sizes = dict(observation_size=5, action_size=2, policy_hidden_sizes=(8, 8), value_hidden_sizes=(8, 8))
    key = jax.random.PRNGKey(0)
    policy, value = networks_lib.init_params(
        networks_lib.make_networks(**sizes, weight_init="orthogonal"), key)
    hidden = np.asarray(policy["params"]["hidden_1"]["kernel"])
    np.testing.assert_allclose(hidden.T @ hidden, 2.0 * np.eye(8), atol=1e-5)  # gain sqrt(2)
    mean = np.asarray(policy["params"]["mean"]["kernel"])
    np.testing.assert_allclose(mean.T @ mean, 1e-4 * np.eye(2), atol=1e-8)  # last_layer_scale 0.01
    np.testing.assert_allclose(np.linalg.norm(value["params"]["value"]["kernel"]), 1.0, rtol=1e-5)
    assert not np.asarray(policy["params"]["hidden_0"]["bias"]).any()
    default = networks_lib.init_params(networks_lib.make_networks(**sizes), key)
    lecun = networks_lib.init_params(networks_lib.make_networks(**sizes, weight_init="lecun_normal"), key)
    for a, b in zip(jax.tree_util.tree_leaves(default), jax.tree_util.tree_leaves(lecun)):
        np.testing.assert_array_equal(a, b)
    assert not np.allclose(default[0]["params"]["hidden_1"]["kernel"], hidden)
    built = NPGBuilder(NPGConfig(weight_init="orthogonal", policy_hidden_sizes=(8, 8),
                                 value_hidden_sizes=(8, 8))).make_networks(5, 2)
    assert built.policy.weight_init == built.value.weight_init == "orthogonal"


def test_unknown_weight_init_names_the_choices():
    with pytest.raises(ValueError, match="lecun_normal, orthogonal"):
        NPGConfig(weight_init="xavier")
    with pytest.raises(ValueError, match="lecun_normal, orthogonal"):
        networks_lib.make_networks(5, 2, weight_init="xavier")
