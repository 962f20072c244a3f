"""The NPG actor: samples from the Gaussian policy with a NumPy forward pass.

A jitted JAX call on the CPU costs tens of microseconds of dispatch per step,
comparable to a physics step; the same MLP in NumPy costs a few (measured by
bench/agents.py: bench/README.md, 'Agents'). This module imports no JAX, so actor
processes stay light.
"""

import dataclasses

import dm_env
import numpy as np

from tdrl_suite.agents import flattening, interfaces, types, variable_utils


def policy_forward(params: dict, observation: np.ndarray):
    """NumPy twin of ``networks.GaussianPolicy``: (mean, log_std) for observations."""
    layers = params["params"]
    x = (observation - layers["input_mean"]) / layers["input_std"]
    i = 0
    while f"hidden_{i}" in layers:
        layer = layers[f"hidden_{i}"]
        x = np.tanh(x @ layer["kernel"] + layer["bias"])
        i += 1
    mean = x @ layers["mean"]["kernel"] + layers["mean"]["bias"]
    return mean, layers["log_std"]


class NPGActor(interfaces.EpisodicActor):
    """Acts from the parameters its variable client last pulled.

    The policy's observation is the flattened environment observation followed
    by the conditioner's per-episode features (none without a conditioner).
    Recorded actions are the Gaussian samples; the environment gets them clipped
    to its action spec.
    """

    def __init__(
        self,
        variable_client: variable_utils.VariableClient,
        action_spec: dm_env.specs.BoundedArray,
        adder: types.TrajectoryAdder | None = None,
        conditioner: interfaces.EpisodeConditioner | None = None,
        deterministic: bool = False,
        seed: int = 0,
    ):
        self._client = variable_client
        self._low = np.asarray(action_spec.minimum, np.float32)
        self._high = np.asarray(action_spec.maximum, np.float32)
        self._dtype = action_spec.dtype
        self._adder = adder
        self._conditioner = conditioner
        self._deterministic = deterministic
        self._rng = np.random.default_rng(seed)
        self._features = np.zeros((0,), np.float32)
        self._last_observation = None
        self._last_policy_observation = None
        self._last_sample = None
        self.last_extras: dict = {}

    def reseed(self, seed: int):
        self._rng = np.random.default_rng([int(seed), 1])

    def _policy_observation(self, observation):
        if observation is self._last_observation:
            return self._last_policy_observation
        policy_observation = flattening.flatten_observation(observation)
        if self._features.size:
            policy_observation = np.concatenate([policy_observation, self._features])
        self._last_observation = observation
        self._last_policy_observation = policy_observation
        return policy_observation

    def observe_first(self, timestep: dm_env.TimeStep):
        self._last_observation = None
        if self._conditioner is None:
            self._features, self.last_extras = np.zeros((0,), np.float32), {}
        else:
            features, self.last_extras = self._conditioner(timestep, self._rng)
            self._features = np.asarray(features, np.float32).ravel()
            if self._features.shape != (self._conditioner.feature_size,):
                raise ValueError(
                    f"conditioner returned {self._features.shape[0]} features, declared "
                    f"feature_size {self._conditioner.feature_size}"
                )
        if self._adder is not None:
            self._adder.add_first(self._policy_observation(timestep.observation), self.last_extras)

    def select_action(self, observation) -> np.ndarray:
        mean, log_std = policy_forward(self._client.params["policy"], self._policy_observation(observation))
        if self._deterministic:
            sample = mean
        else:
            sample = mean + np.exp(log_std) * self._rng.standard_normal(mean.shape, np.float32)
        self._last_sample = sample
        return self._clip_to_spec(sample)

    def _clip_to_spec(self, action: np.ndarray) -> np.ndarray:
        # np.minimum/np.maximum: a third of np.clip's cost on small arrays.
        return np.minimum(np.maximum(action, self._low), self._high).astype(self._dtype)

    def observe(self, action: np.ndarray, next_timestep: dm_env.TimeStep):
        del action  # The unclipped sample is what the policy's log-likelihood needs.
        if self._adder is not None:
            self._adder.add(
                self._last_sample,
                next_timestep.reward,
                next_timestep.discount,
                self._policy_observation(next_timestep.observation),
            )

    def update(self, wait: bool = False):
        self._client.update(wait)


@dataclasses.dataclass(frozen=True)
class NPGActorFactory:
    """Picklable recipe for an ``NPGActor`` in a worker (process or Ray actor)."""

    deterministic: bool = False

    def __call__(self, environment, variable_client, adder, conditioner=None) -> NPGActor:
        return NPGActor(
            variable_client,
            environment.action_spec(),
            adder=adder,
            conditioner=conditioner,
            deterministic=self.deterministic,
        )


class ScriptedActor(NPGActor):
    """Acts with a scripted expert but records like an ``NPGActor`` (for DAPG's demos).

    The expert has ``reset(timestep)`` and ``__call__(timestep) -> action``; the
    recorded observations carry the same conditioner features the policy will see.

    With ``action_noise`` > 0 (DART, Laskey et al. 2017) the environment executes the
    expert's action plus Gaussian noise of that standard deviation (in the action
    spec's units, [-1, 1] for Relocate), clipped to the spec, while the recorded action
    stays the expert's clean one: the closed-loop expert recovers from the perturbed
    states it is driven into and labels them. The noise is drawn from its own stream,
    seeded by ``reseed(episode_seed)``, so an episode's data is reproducible and the
    conditioner's draws are the same with and without noise.
    """

    NOISE_STREAM = 2  # ``reseed``: default_rng([episode seed, NOISE_STREAM]); NPGActor uses 1.

    def __init__(self, expert, *args, action_noise: float = 0.0, **kwargs):
        super().__init__(*args, **kwargs)
        if not action_noise >= 0.0:
            raise ValueError(f"action_noise must be >= 0, got {action_noise}")
        self._expert = expert
        self._timestep = None
        self._action_noise = float(action_noise)
        self._noise_rng = np.random.default_rng([0, self.NOISE_STREAM])

    def reseed(self, seed: int):
        super().reseed(seed)
        self._noise_rng = np.random.default_rng([int(seed), self.NOISE_STREAM])

    def observe_first(self, timestep: dm_env.TimeStep):
        super().observe_first(timestep)  # The conditioner may set the task's target first.
        self._expert.reset(timestep)
        self._timestep = timestep

    def select_action(self, observation) -> np.ndarray:
        self._policy_observation(observation)
        action = np.asarray(self._expert(self._timestep), np.float32)
        self._last_sample = action  # The label: the expert's clean action.
        if self._action_noise:
            action = action + self._action_noise * self._noise_rng.standard_normal(
                action.shape, np.float32)
        return self._clip_to_spec(action)

    def observe(self, action: np.ndarray, next_timestep: dm_env.TimeStep):
        super().observe(action, next_timestep)
        self._timestep = next_timestep


@dataclasses.dataclass(frozen=True)
class ScriptedActorFactory:
    """Picklable recipe for a ``ScriptedActor``; ``expert_factory(environment)`` builds the expert.

    ``action_noise``: standard deviation of the noise added to the executed actions (DART).
    """

    expert_factory: object
    action_noise: float = 0.0

    def __call__(self, environment, variable_client, adder, conditioner=None) -> ScriptedActor:
        return ScriptedActor(
            self.expert_factory(environment),
            variable_client,
            environment.action_spec(),
            adder=adder,
            conditioner=conditioner,
            action_noise=self.action_noise,
        )
