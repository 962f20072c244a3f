"""The NPG learner (mjrl's NPG in JAX): one jitted update per batch.

An update (Rajeswaran et al. 2017; Kakade 2001):
  0. optionally, the running observation statistics take in the batch and re-standardise
     the policy's inputs (outputs unchanged) and the value function's;
  1. GAE advantages from the current value function, whitened;
  2. the vanilla policy gradient g of the importance-weighted surrogate;
  3. x = F^-1 g by conjugate gradient, with Fisher-vector products of the mean
     KL computed as J^T M J v (one linearisation, one vjp; no explicit matrix);
  4. theta += sqrt(delta / g'x) x, so that the quadratic model of the KL is delta / 2;
  5. rejection of a non-finite step or one whose measured KL exceeds max_kl_factor * delta;
     or, with a line search, the step shrunk until it passes and its sampled surrogate
     improves (TRPO's backtracking, Schulman et al. 2015);
  6. a value fit by Adam on discounted returns (or GAE's lambda-returns), after the policy step.

With demonstrations (DAPG, Rajeswaran et al. 2018) the gradient of step 2 gains
the term w * sum over demo pairs of grad log pi(a|s), normalised like the on-policy
part, with w = lambda0 * lambda1^k at iteration k (mjrl's dapg.py: demo pairs get a
constant advantage against the whitened on-policy ones); the Fisher stays on-policy.
"""

import dataclasses
import functools
import math
from typing import NamedTuple

import flax.serialization
import jax
import jax.numpy as jnp
import numpy as np
import optax
from absl import logging
from jax.flatten_util import ravel_pytree

from tdrl_suite import atomic
from tdrl_suite.agents import interfaces, types
from tdrl_suite.agents.npg import dapg
from tdrl_suite.agents.npg import networks as networks_lib
from tdrl_suite.agents.npg.natural_gradient import (
    conjugate_gradient,
    discounted_returns,
    generalized_advantages,
    lambda_returns,
    make_fisher_vector_product,
    mean_kl,
)

# ----------------------------------------------------------------------------
# The jitted update
# ----------------------------------------------------------------------------


class ObservationStatistics(NamedTuple):
    """Running count, mean and (population) variance of the on-policy observations."""

    count: jax.Array
    mean: jax.Array
    variance: jax.Array


class LearnerState(NamedTuple):
    policy_params: dict
    value_params: dict
    value_opt_state: optax.OptState
    observation_statistics: ObservationStatistics
    key: jax.Array


@dataclasses.dataclass(frozen=True)
class UpdateConfig:
    """The hyper-parameters of the jitted update (see ``NPGConfig`` for each one's meaning).

    Hashable, so learners built alike share one compilation.
    """

    horizon: int
    discount: float
    gae_lambda: float
    normalized_step_size: float
    fvp_damping: float
    cg_iterations: int
    cg_residual_tolerance: float
    min_log_std: float
    line_search_steps: int
    line_search_shrink: float
    value_learning_rate: float
    value_batch_size: int
    value_epochs: int
    observation_clip: float
    scale_value_targets: bool
    value_targets: str
    normalize_observations: bool


def rescale_value_output(value_params, targets, weights):
    """``value_params`` with ``return_scale`` set to the RMS of the weighted ``targets`` and
    the output layer divided by the change, so every prediction stays the same (the
    scale-only form of PopArt, van Hasselt et al. 2016); unchanged if the targets are all 0."""
    rms = jnp.sqrt(jnp.sum(weights * targets**2) / jnp.maximum(jnp.sum(weights), 1.0))
    params = value_params["params"]
    old = params["return_scale"]
    new = jnp.where(rms > 1e-8, rms, old)
    head = jax.tree.map(lambda x: x * (old / new), params["value"])
    return {**value_params, "params": {**params, "value": head, "return_scale": new}}


# The smallest std the running input standardisation divides by, in the observation's own
# units: a dimension that has stayed constant so far must not turn a later change into a
# huge input.
OBSERVATION_STD_FLOOR = 1e-2


def _masked_moments(x, mask, axis=None):
    """Mean and variance of ``x`` over the entries where ``mask`` (broadcast to it) is 1,
    reduced over ``axis`` (None: all)."""
    total = jnp.maximum(jnp.sum(mask), 1.0)
    mean = jnp.sum(mask * x, axis=axis) / total
    return mean, jnp.sum(mask * (x - mean) ** 2, axis=axis) / total


def merge_observation_statistics(statistics: ObservationStatistics, observations, weights):
    """``statistics`` updated with the rows of ``observations`` (N, D) where ``weights`` is 1
    (Chan et al.'s pairwise merge of counts, means and variances)."""
    count = jnp.sum(weights)
    mean, variance = _masked_moments(observations, weights[:, None], axis=0)
    total = statistics.count + count
    delta = mean - statistics.mean
    share = count / jnp.maximum(total, 1.0)
    return ObservationStatistics(
        count=total,
        mean=statistics.mean + delta * share,
        variance=(statistics.variance * statistics.count + variance * count
                  + delta**2 * statistics.count * share) / jnp.maximum(total, 1.0),
    )


def _statistics_std(statistics: ObservationStatistics):
    return jnp.maximum(jnp.sqrt(statistics.variance), OBSERVATION_STD_FLOOR)


def restandardize_policy_inputs(policy_params, mean, std):
    """``policy_params`` with its input standardisation set to ``mean`` / ``std`` and the
    first layer re-expressed so that every output stays the same: (x - m) / s @ W + b equals
    (x - m') / s' @ (W s' / s) + b + (m' - m) / s @ W."""
    params = policy_params["params"]
    old_mean, old_std = params["input_mean"], params["input_std"]
    name = "hidden_0" if "hidden_0" in params else "mean"  # The layer that reads the inputs.
    first = params[name]
    kernel = first["kernel"] * (std / old_std)[:, None]
    bias = first["bias"] + ((mean - old_mean) / old_std) @ first["kernel"]
    return {**policy_params, "params": {**params, "input_mean": mean, "input_std": std,
                                        name: {"kernel": kernel, "bias": bias}}}


def make_policy_step(policy: networks_lib.GaussianPolicy, config: UpdateConfig):
    """Builds the policy's natural-gradient step on one batch:
    (policy_params, flat observations, actions, whitened advantages, weights, demos,
    demo_weight, max_kl) -> (new policy_params, metrics). ``bench/step_reference.py``
    sets it beside sb3-contrib TRPO's step on the same batch."""
    c = config

    def policy_step(
        policy_params, observations, actions, advantages, weights, demos, demo_weight, max_kl
    ):
        total = jnp.sum(weights)
        old_mean, old_log_std = jax.lax.stop_gradient(policy.apply(policy_params, observations))
        old_log_prob = networks_lib.gaussian_log_prob(old_mean, old_log_std, actions)
        fvp, flat, unravel = make_fisher_vector_product(
            policy, policy_params, observations, weights, c.fvp_damping
        )

        def surrogate(flat_params):
            mean, log_std = policy.apply(unravel(flat_params), observations)
            ratio = jnp.exp(networks_lib.gaussian_log_prob(mean, log_std, actions) - old_log_prob)
            demo_mean, _ = policy.apply(unravel(flat_params), demos[0])
            demo_log_prob = networks_lib.gaussian_log_prob(demo_mean, log_std, demos[1])
            return (
                jnp.sum(weights * ratio * advantages) + demo_weight * jnp.sum(demo_log_prob)
            ) / total

        surrogate_before, gradient = jax.value_and_grad(surrogate)(flat)
        direction, cg_steps, cg_residual = conjugate_gradient(
            fvp, gradient, c.cg_iterations, c.cg_residual_tolerance
        )
        g_dot_x = jnp.vdot(gradient, direction)
        alpha = jnp.sqrt(c.normalized_step_size / jnp.maximum(g_dot_x, 1e-20))
        step = alpha * direction

        def candidate(fraction):
            params = unravel(flat + fraction * step)
            log_std = jnp.maximum(params["params"]["log_std"], c.min_log_std)
            return {**params, "params": {**params["params"], "log_std": log_std}}

        def judge(fraction):
            params = candidate(fraction)
            kl = mean_kl(policy, policy_params, params, observations, weights)
            gain = surrogate(ravel_pytree(params)[0]) - surrogate_before
            finite = jnp.all(jnp.isfinite(ravel_pytree(params)[0])) & jnp.isfinite(kl)
            ok = finite & (g_dot_x > 0) & (kl <= max_kl)
            if c.line_search_steps:
                ok = ok & (gain > 0)
            return ok, kl, gain

        # Without a line search the whole step is taken or refused (mjrl's NPG); with one,
        # the step shrinks until its KL and sampled surrogate pass (TRPO's backtracking).
        fractions = c.line_search_shrink ** jnp.arange(max(c.line_search_steps, 1), dtype=flat.dtype)
        oks, kls, gains = jax.vmap(judge)(fractions)
        first = jnp.argmax(oks)
        accepted = oks[first]
        fraction = jnp.where(accepted, fractions[first], 0.0)
        new_params = jax.tree.map(
            lambda new, old: jnp.where(accepted, new, old), candidate(fractions[first]), policy_params
        )
        quadratic_kl = 0.5 * jnp.vdot(step, fvp(step) - c.fvp_damping * step)
        metrics = {
            "policy_accepted": accepted,
            "kl": jnp.where(accepted, kls[first], kls[0]),
            "quadratic_kl": quadratic_kl,
            "surrogate_gain": jnp.where(accepted, gains[first], 0.0),
            "step_fraction": fraction,
            "gradient_norm": jnp.linalg.norm(gradient),
            "step_norm": jnp.linalg.norm(step),
            "g_dot_natural_gradient": g_dot_x,
            "cg_iterations": cg_steps,
            "cg_residual": cg_residual,
        }
        return new_params, metrics

    return policy_step


def make_update(
    networks: networks_lib.NPGNetworks,
    value_optimizer: optax.GradientTransformation,
    config: UpdateConfig,
):
    """Builds the update: (state, batch arrays, demo arrays, demo_weight, max_kl) -> (state, metrics)."""
    value = networks.value
    time_features = networks.value_time_features
    c = config
    policy_step = make_policy_step(networks.policy, config)

    def value_fit(value_params, opt_state, features, targets, weights, key):
        size = features.shape[0]
        num_batches = math.ceil(size / c.value_batch_size)
        padding = num_batches * c.value_batch_size - size
        features = jnp.pad(features, ((0, padding), (0, 0)))
        targets = jnp.pad(targets, (0, padding))
        weights = jnp.pad(weights, (0, padding))

        def loss_fn(params, x, y, w):
            error = value.apply(params, x) - y
            return jnp.sum(w * error**2) / jnp.maximum(jnp.sum(w), 1.0)

        def minibatch(carry, indices):
            params, opt = carry
            w = weights[indices]
            grads = jax.grad(loss_fn)(params, features[indices], targets[indices], w)
            updates, new_opt = value_optimizer.update(grads, opt, params)
            new_params = optax.apply_updates(params, updates)
            # All-padding minibatches would still move Adam's moments: skip them.
            keep = jnp.sum(w) > 0
            carry = jax.tree.map(
                lambda new, old: jnp.where(keep, new, old), (new_params, new_opt), (params, opt)
            )
            return carry, None

        def epoch(carry, epoch_key):
            # Shuffle real samples to the front so padding fills whole trailing batches.
            priority = jnp.where(weights > 0, jax.random.uniform(epoch_key, weights.shape), 2.0)
            order = jnp.argsort(priority).reshape(num_batches, c.value_batch_size)
            carry, _ = jax.lax.scan(minibatch, carry, order)
            return carry, None

        loss_before = loss_fn(value_params, features, targets, weights)
        (new_params, new_opt), _ = jax.lax.scan(
            epoch, (value_params, opt_state), jax.random.split(key, c.value_epochs)
        )
        loss_after = loss_fn(new_params, features, targets, weights)
        accepted = jnp.isfinite(loss_after)
        new_params, new_opt = jax.tree.map(
            lambda new, old: jnp.where(accepted, new, old),
            (new_params, new_opt),
            (value_params, opt_state),
        )
        metrics = {
            "value_accepted": accepted,
            "value_loss_before": loss_before,
            "value_loss_after": loss_after,
        }
        return new_params, new_opt, metrics

    def update(
        state: LearnerState,
        observations,
        actions,
        rewards,
        mask,
        terminated,
        demo_observations,
        demo_actions,
        demo_weight,
        max_kl,
    ):
        """One iteration; demo arrays may have zero rows (plain NPG).

        ``demo_weight`` and ``max_kl`` (the rejection threshold) are traced, so
        learners that differ only in them share one compilation.
        """
        key, value_key = jax.random.split(state.key)
        num_obs = observations.shape[-1]
        flat_weights = mask.reshape(-1)
        flat_observations = observations[:, :-1].reshape(-1, num_obs)
        statistics, policy_params = state.observation_statistics, state.policy_params
        if c.normalize_observations:
            merged = merge_observation_statistics(statistics, flat_observations, flat_weights)
            policy_params = restandardize_policy_inputs(
                policy_params, merged.mean, _statistics_std(merged))
            # The values come from the statistics the value function was fitted with; the
            # fit moves it to the merged ones, which the next update reads it with.
            features, fit_features = (
                networks_lib.value_features((observations - s.mean) / _statistics_std(s),
                                            c.horizon, c.observation_clip, time_features)
                for s in (statistics, merged))
            statistics = merged
        else:
            features = networks_lib.value_features(
                observations, c.horizon, c.observation_clip, time_features)
            fit_features = features
        values = value.apply(state.value_params, features)
        raw_advantages = generalized_advantages(
            rewards, values, mask, terminated, c.discount, c.gae_lambda
        )
        adv_mean, adv_variance = _masked_moments(raw_advantages, mask)
        advantages = mask * (raw_advantages - adv_mean) / (jnp.sqrt(adv_variance) + 1e-6)

        policy_params, policy_metrics = policy_step(
            policy_params,
            flat_observations,
            actions.reshape(-1, actions.shape[-1]),
            advantages.reshape(-1),
            flat_weights,
            (demo_observations, demo_actions),
            demo_weight,
            max_kl,
        )
        if c.value_targets == "lambda_return":  # TRPO's and PPO's: bootstrapped, lower variance.
            targets = lambda_returns(raw_advantages, values, mask)
        else:  # mjrl's: Monte-Carlo rewards-to-go.
            targets = discounted_returns(rewards, mask, c.discount)
        # sb3's explained variance: of the value targets, by the values the advantages used.
        target_variance = _masked_moments(targets, mask)[1]
        residual_variance = _masked_moments(targets - values[:, :-1], mask)[1]
        explained_variance = 1.0 - residual_variance / jnp.maximum(target_variance, 1e-12)
        value_params = state.value_params
        if c.scale_value_targets:
            value_params = rescale_value_output(value_params, targets, mask)
        value_params, value_opt_state, value_metrics = value_fit(
            value_params,
            state.value_opt_state,
            fit_features[:, :-1].reshape(-1, fit_features.shape[-1]),
            targets.reshape(-1),
            flat_weights,
            value_key,
        )
        new_state = LearnerState(policy_params, value_params, value_opt_state, statistics, key)
        log_std = policy_params["params"]["log_std"]
        metrics = {**policy_metrics, **value_metrics, "log_std_mean": jnp.mean(log_std),
                   "value_explained_variance": explained_variance}
        return new_state, metrics

    return update


@functools.lru_cache(maxsize=None)
def _jitted_functions(networks, config: UpdateConfig):
    """(init, update), jitted once per distinct network and update config.

    Compiling the update takes seconds on a CPU; learners built alike share it.
    """
    optimizer = optax.adam(config.value_learning_rate)

    def init(key):
        init_key, state_key = jax.random.split(key)
        policy_params, value_params = networks_lib.init_params(networks, init_key)
        size = networks.observation_size
        statistics = ObservationStatistics(
            jnp.zeros(()), jnp.zeros((size,)), jnp.ones((size,)))
        return LearnerState(policy_params, value_params, optimizer.init(value_params), statistics,
                            state_key)

    update = make_update(networks, optimizer, config)
    return jax.jit(init), jax.jit(update)


# ----------------------------------------------------------------------------
# The learner
# ----------------------------------------------------------------------------


class NPGLearner(interfaces.Learner):
    """Holds the NPG state, checks batches are on-policy and serves parameters."""

    VARIABLE_NAMES = ("policy", "value", "version")

    def __init__(
        self,
        networks: networks_lib.NPGNetworks,
        *,
        seed: int,
        update_config: UpdateConfig,
        max_kl_factor: float,
        demonstrations: types.Demonstrations | None = None,
        demo_weight_initial: float = 0.1,
        demo_weight_decay: float = 0.95,
    ):
        """``demonstrations`` turn on DAPG's demo term, weighted initial * decay^k."""
        self._networks = networks
        self._horizon = update_config.horizon
        self._max_kl = max_kl_factor * update_config.normalized_step_size
        init, self._update = _jitted_functions(networks, update_config)
        self._state = init(jax.random.PRNGKey(seed))
        self._version = 0
        if demonstrations is None:
            observations = np.zeros((0, networks.observation_size), np.float32)
            actions = np.zeros((0, networks.action_size), np.float32)
            demo_weight_initial = 0.0
        else:
            observations, actions = demonstrations.observations, demonstrations.actions
        expected = (networks.observation_size, networks.action_size)
        found = (observations.shape[1], actions.shape[1])
        if found != expected:
            raise ValueError(
                f"demonstrations have observation and action sizes {found}, policy has {expected}"
            )
        self._demonstrations = (jnp.asarray(observations), jnp.asarray(actions))
        self._demo_weight = (demo_weight_initial, demo_weight_decay)

    @property
    def version(self) -> int:
        return self._version

    @property
    def state(self) -> LearnerState:
        return self._state

    def step(self, batch: types.Batch) -> dict:
        if batch.version != self._version:
            raise ValueError(
                f"off-policy batch: trajectories from version {batch.version}, "
                f"learner is at version {self._version}"
            )
        expected = (self._horizon + 1, self._networks.observation_size)
        if batch.observations.shape[1:] != expected:
            raise ValueError(
                f"batch observations have shape {batch.observations.shape}, expected "
                f"(N, {expected[0]}, {expected[1]}) for horizon {self._horizon}"
            )
        demo_weight = self._demo_weight[0] * self._demo_weight[1] ** self._version
        self._state, metrics = self._update(
            self._state,
            batch.observations,
            batch.actions,
            batch.rewards,
            batch.mask,
            batch.terminated,
            *self._demonstrations,
            np.float32(demo_weight),
            np.float32(self._max_kl),
        )
        metrics = {name: np.asarray(value).item() for name, value in metrics.items()}
        if not metrics["policy_accepted"]:
            logging.warning(
                "NPG update %d rejected, policy unchanged: kl=%.4g (limit %.4g), g'F^-1g=%.4g",
                self._version,
                metrics["kl"],
                self._max_kl,
                metrics["g_dot_natural_gradient"],
            )
        if not metrics["value_accepted"]:
            logging.warning("value fit %d gave a non-finite loss; value unchanged", self._version)
        returns = (batch.rewards * batch.mask).sum(axis=1)
        metrics.update(
            version=self._version,
            episode_return_mean=float(returns.mean()),
            episode_length_mean=float(batch.lengths.mean()),
            num_steps=int(batch.mask.sum()),
            demo_weight=demo_weight,
        )
        self._version += 1
        return metrics

    def behaviour_clone(self, demonstrations: types.Demonstrations, **settings) -> dict:
        """DAPG's initialisation: fits the policy mean to demonstrations before any update.

        ``settings`` are `dapg.behaviour_cloning`'s (epochs, batch size, learning rate,
        input standardisation and its floor, cosine decay).
        """
        if self._version != 0:
            raise ValueError(f"behaviour cloning initialises a policy; learner is at version {self._version}")
        policy_params, metrics = dapg.behaviour_cloning(
            self._networks,
            self._state.policy_params,
            demonstrations,
            seed=int(jax.random.randint(self._state.key, (), 0, 2**31 - 1)),
            **settings,
        )
        self._state = self._state._replace(policy_params=policy_params)
        return metrics

    def get_variables(self, names):
        variables = {
            "policy": self._state.policy_params,
            "value": self._state.value_params,
            "version": self._version,
        }
        unknown = [name for name in names if name not in variables]
        if unknown:
            raise ValueError(f"unknown variables {unknown}; valid names are {self.VARIABLE_NAMES}")
        return [variables[name] for name in names]

    def save(self, path: str):
        payload = flax.serialization.to_bytes({"state": self._state, "version": self._version})
        with atomic.atomic_open(path) as f:
            f.write(payload)

    def restore(self, path: str):
        """Loads a checkpoint written by ``save``; ValueError if it is not one of this learner.

        The file must unpack and match this learner's parameter structure, shapes and
        dtypes; nothing changes when it does not.
        """
        with open(path, "rb") as f:
            payload = f.read()
        target = {"state": self._state, "version": self._version}
        try:
            raw = flax.serialization.msgpack_restore(payload)
            state = raw.get("state") if isinstance(raw, dict) else None
            if isinstance(state, dict) and "observation_statistics" not in state:
                # Written before observation normalisation existed, so by a learner that
                # never normalised: it continues with unused, fresh statistics.
                state["observation_statistics"] = flax.serialization.to_state_dict(
                    self._state.observation_statistics)
            restored = flax.serialization.from_state_dict(target, raw)
        except Exception as error:  # msgpack and flax raise several types for a bad file.
            raise ValueError(f"{path} is not an NPG learner checkpoint: {error}") from error
        expected, found = jax.tree.structure(target), jax.tree.structure(restored)
        if expected != found:
            raise ValueError(f"{path} holds another learner's state: structure {found}, expected {expected}")
        for want, got in zip(jax.tree.leaves(target), jax.tree.leaves(restored)):
            if np.shape(want) != np.shape(got) or np.asarray(want).dtype != np.asarray(got).dtype:
                raise ValueError(
                    f"{path} holds another network: an array of shape {np.shape(got)} "
                    f"{np.asarray(got).dtype} where this learner has {np.shape(want)} {np.asarray(want).dtype}")
        self._state = jax.tree.map(jnp.asarray, restored["state"])
        self._version = int(restored["version"])
