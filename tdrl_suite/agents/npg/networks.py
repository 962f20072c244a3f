"""NPG networks: mjrl's Gaussian MLP policy and MLP value function, in Flax."""

import functools
from collections.abc import Sequence
from typing import NamedTuple

import flax.linen as nn
import jax
import jax.numpy as jnp

from tdrl_suite.agents.npg.config import check_weight_init

# 'orthogonal' follows sb3's and CleanRL's TRPO and PPO: orthogonal matrices of gain
# sqrt(2) in the hidden layers, last_layer_scale at the policy's output and 1 at the
# value's. Biases start at zero under either initialisation.
HIDDEN_ORTHOGONAL_GAIN = 2.0**0.5


def _scaled(initializer, scale: float):
    def init(key, shape, dtype=jnp.float32):
        return initializer(key, shape, dtype) * scale

    return init


def _kernel_init(weight_init: str, output_scale: float | None = None):
    """The kernel initialiser under ``weight_init`` of a hidden layer (``output_scale``
    None) or of an output layer scaled by ``output_scale``."""
    check_weight_init(weight_init)
    if weight_init == "orthogonal":
        return nn.initializers.orthogonal(
            scale=HIDDEN_ORTHOGONAL_GAIN if output_scale is None else output_scale)
    if output_scale is None or output_scale == 1.0:
        return nn.initializers.lecun_normal()
    return _scaled(nn.initializers.lecun_normal(), output_scale)


def _tanh_layers(x, hidden_sizes: Sequence[int], weight_init: str):
    """The hidden tanh layers ``hidden_0``, ``hidden_1``, ... of the calling module."""
    for i, size in enumerate(hidden_sizes):
        x = jnp.tanh(nn.Dense(size, name=f"hidden_{i}", kernel_init=_kernel_init(weight_init))(x))
    return x


class GaussianPolicy(nn.Module):
    """tanh MLP mean with a state-independent log standard deviation.

    Layers are named ``hidden_i`` and ``mean`` so that the actor's NumPy forward
    pass can read the same parameters. The inputs are first standardised by
    ``input_mean`` / ``input_std`` (identity at initialisation; behaviour cloning sets
    them from the demonstrations). They sit behind a stop-gradient, so neither
    gradient steps nor NPG's natural gradient (zero Fisher there) ever move them.
    """

    hidden_sizes: Sequence[int]
    action_size: int
    init_log_std: float = 0.0
    last_layer_scale: float = 0.01
    weight_init: str = "lecun_normal"

    @nn.compact
    def __call__(self, observations):
        size = observations.shape[-1]
        input_mean = self.param("input_mean", nn.initializers.zeros, (size,))
        input_std = self.param("input_std", nn.initializers.ones, (size,))
        x = (observations - jax.lax.stop_gradient(input_mean)) / jax.lax.stop_gradient(input_std)
        x = _tanh_layers(x, self.hidden_sizes, self.weight_init)
        # mjrl scales the last layer by 1e-2 so the initial policy is near zero-mean.
        mean = nn.Dense(
            self.action_size,
            name="mean",
            kernel_init=_kernel_init(self.weight_init, self.last_layer_scale),
        )(x)
        log_std = self.param(
            "log_std", nn.initializers.constant(self.init_log_std), (self.action_size,)
        )
        return mean, log_std


class ValueNetwork(nn.Module):
    """tanh MLP from value features (observation and time) to a scalar value.

    The output layer predicts the value in units of ``return_scale`` (1 at
    initialisation; the learner sets it to the returns' scale, see
    ``learning.rescale_value_output``), which sits behind a stop-gradient: returns of
    hundreds would otherwise take the output layer thousands of Adam steps to reach.
    """

    hidden_sizes: Sequence[int]
    weight_init: str = "lecun_normal"

    @nn.compact
    def __call__(self, features):
        x = _tanh_layers(features, self.hidden_sizes, self.weight_init)
        scale = self.param("return_scale", nn.initializers.ones, ())
        value = nn.Dense(1, name="value", kernel_init=_kernel_init(self.weight_init, 1.0))(x)
        return value[..., 0] * jax.lax.stop_gradient(scale)


class NPGNetworks(NamedTuple):
    policy: GaussianPolicy
    value: ValueNetwork
    observation_size: int
    action_size: int
    value_time_features: bool = True


def make_networks(
    observation_size: int,
    action_size: int,
    policy_hidden_sizes: Sequence[int] = (64, 64),
    value_hidden_sizes: Sequence[int] = (64, 64),
    init_log_std: float = 0.0,
    last_layer_scale: float = 0.01,
    value_time_features: bool = True,
    weight_init: str = "lecun_normal",
) -> NPGNetworks:
    if observation_size <= 0 or action_size <= 0:
        raise ValueError(
            f"observation_size and action_size must be positive, got "
            f"{observation_size} and {action_size}"
        )
    check_weight_init(weight_init)
    return NPGNetworks(
        policy=GaussianPolicy(
            tuple(policy_hidden_sizes), action_size, init_log_std, last_layer_scale, weight_init
        ),
        value=ValueNetwork(tuple(value_hidden_sizes), weight_init),
        observation_size=observation_size,
        action_size=action_size,
        value_time_features=value_time_features,
    )


def value_features(observations, horizon: int, clip: float, time_features: bool = True):
    """Value inputs: clipped observations, with ``time_features`` plus mjrl's t, t^2, t^3
    (t = step / horizon).

    ``observations`` is (..., T, D) with the time axis second to last.
    """
    clipped = jnp.clip(observations, -clip, clip)
    if not time_features:
        return clipped
    steps = observations.shape[-2]
    t = jnp.arange(steps, dtype=observations.dtype) / horizon
    t = jnp.broadcast_to(t[:, None], observations.shape[:-1] + (1,))
    return jnp.concatenate([clipped, t, t**2, t**3], axis=-1)


def value_feature_size(observation_size: int, time_features: bool = True) -> int:
    return observation_size + (3 if time_features else 0)


def gaussian_log_prob(mean, log_std, actions):
    """Log density of diagonal Gaussians, summed over the action axis."""
    z = (actions - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * jnp.log(2 * jnp.pi), axis=-1)


def gaussian_kl(mean_p, log_std_p, mean_q, log_std_q):
    """KL(p || q) of diagonal Gaussians, summed over the action axis."""
    var_p, var_q = jnp.exp(2 * log_std_p), jnp.exp(2 * log_std_q)
    return jnp.sum(
        log_std_q - log_std_p + (var_p + (mean_p - mean_q) ** 2) / (2 * var_q) - 0.5,
        axis=-1,
    )


@functools.partial(jax.jit, static_argnums=0)
def init_params(networks: NPGNetworks, key: jax.Array):
    """(policy params, value params) for the networks (jitted: op-by-op init is slow)."""
    policy_key, value_key = jax.random.split(key)
    policy = networks.policy.init(policy_key, jnp.zeros((1, networks.observation_size)))
    features = value_feature_size(networks.observation_size, networks.value_time_features)
    value = networks.value.init(value_key, jnp.zeros((1, features)))
    return policy, value
