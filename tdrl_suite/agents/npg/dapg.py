"""DAPG's additions to NPG: recorded demonstrations and behaviour-cloning initialisation.

Rajeswaran et al. 2018 (the paper's ref 33): clone the demonstrations first, then
train with the demo-augmented gradient that ``learning.make_update`` adds when the
learner holds demonstrations. Defaults follow hand_dapg (batch 32, 5 epochs, lr 1e-3).
"""

import functools
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
import optax

from tdrl_suite.agents import backends, types, variable_utils, workers
from tdrl_suite.agents.npg import acting, networks as networks_lib


def record_demonstrations(
    environment_factory: workers.EnvironmentFactory,
    expert_factory: Callable,
    episode_seeds: Sequence[int],
    conditioner_factory: Callable | None = None,
    *,
    action_noise: float = 0.0,
    backend: str = "local",
    num_workers: int = 1,
    ray_address: str | None = None,
) -> tuple[types.Demonstrations, list[types.Trajectory]]:
    """Runs a scripted expert in the policy's observation format (conditioner included).

    ``expert_factory(environment)`` returns an object with ``reset(timestep)`` and
    ``__call__(timestep) -> action``, like ``tdrl_suite.expert.demos.ScriptedPolicy``.
    ``action_noise`` > 0 records DART demonstrations: the executed actions carry
    Gaussian noise of that standard deviation (seeded per episode), the recorded
    labels are the expert's clean actions (see ``acting.ScriptedActor``).
    The episodes run on ``backend`` (as training's do, see ``backends.make_sampler``);
    each is a function of its seed, so every backend records the same demonstrations.
    """
    spec = workers.WorkerSpec(
        environment_factory,
        acting.ScriptedActorFactory(expert_factory, action_noise=action_noise),
        conditioner_factory,
    )
    source = variable_utils.StaticVariableSource({"policy": {}, "version": 0})
    with backends.make_sampler(backend, spec, num_workers=num_workers,
                               ray_address=ray_address) as sampler:
        trajectories = sampler.collect(source, list(episode_seeds))
    return types.Demonstrations.from_trajectories(trajectories), trajectories


@functools.partial(jax.jit, static_argnums=(0, 5, 6, 7, 8))
def _clone(policy, params, observations, actions, key, epochs, batch_size, learning_rate,
           cosine_decay):
    num_batches = observations.shape[0] // batch_size
    if cosine_decay:
        learning_rate = optax.cosine_decay_schedule(learning_rate, epochs * num_batches)
    optimizer = optax.adam(learning_rate)

    def loss_fn(params, x, y):
        mean, _ = policy.apply(params, x)
        return jnp.mean(jnp.sum((mean - y) ** 2, axis=-1))

    def minibatch(carry, indices):
        params, opt_state = carry
        grads = jax.grad(loss_fn)(params, observations[indices], actions[indices])
        updates, opt_state = optimizer.update(grads, opt_state, params)
        return (optax.apply_updates(params, updates), opt_state), None

    def epoch(carry, epoch_key):
        order = jax.random.permutation(epoch_key, observations.shape[0])
        order = order[: num_batches * batch_size].reshape(num_batches, batch_size)
        return jax.lax.scan(minibatch, carry, order)[0], None

    (cloned, _), _ = jax.lax.scan(
        epoch, (params, optimizer.init(params)), jax.random.split(key, epochs)
    )
    return cloned, loss_fn(params, observations, actions), loss_fn(cloned, observations, actions)


def standardize_inputs(policy_params, observations, std_floor: float = 1e-2):
    """``policy_params`` with ``input_mean`` / ``input_std`` set to the observations' statistics.

    ``std_floor`` bounds the std from below: a feature the expert keeps almost constant
    (a finger joint it never moves, the pose prior's output) must not turn the small
    deviations of the policy's own episodes into huge inputs.
    """
    if not std_floor > 0:
        raise ValueError(f"std_floor must be positive, got {std_floor}")
    observations = np.asarray(observations, np.float64)
    params = dict(policy_params["params"])
    params["input_mean"] = jnp.asarray(observations.mean(axis=0), jnp.float32)
    params["input_std"] = jnp.asarray(np.maximum(observations.std(axis=0), std_floor), jnp.float32)
    return {**policy_params, "params": params}


def behaviour_cloning(
    networks: networks_lib.NPGNetworks,
    policy_params,
    demonstrations: types.Demonstrations,
    *,
    seed: int,
    epochs: int = 5,
    batch_size: int = 32,
    learning_rate: float = 1e-3,
    standardize: bool = True,
    input_std_floor: float = 1e-2,
    cosine_decay: bool = False,
):
    """Fits the policy mean to the demonstrations (MSE, Adam); returns (params, metrics).

    With ``standardize`` the policy's inputs are first standardised by the
    demonstration observations' mean and std (raw joint velocities are tens of times
    larger than positions, and time lies in [0, 1]); they stay fixed after that.
    ``input_std_floor``: see `standardize_inputs`. ``cosine_decay`` anneals the learning
    rate to 0 over the epochs (a constant rate leaves the fit at the minibatch noise).
    """
    count = demonstrations.observations.shape[0]
    if count < batch_size:
        raise ValueError(f"{count} demonstration pairs, fewer than one batch of {batch_size}")
    if standardize:
        policy_params = standardize_inputs(policy_params, demonstrations.observations,
                                           input_std_floor)
    cloned, before, after = _clone(
        networks.policy,
        policy_params,
        jnp.asarray(demonstrations.observations),
        jnp.asarray(demonstrations.actions),
        jax.random.PRNGKey(seed),
        epochs,
        batch_size,
        learning_rate,
        cosine_decay,
    )
    return cloned, {"bc_loss_before": float(before), "bc_loss_after": float(after)}
