"""Acme-shaped interfaces for actors, learners and the loop that joins them.

Acme itself does not install on Python 3.11 with current JAX, so its small
interfaces are written here. The loop that uses them, for one on-policy iteration:

    client = VariableClient(learner)            # pulls the learner's parameters
    actor = SomeActor(client, adder)            # acts, records into the adder
    loop = EnvironmentLoop(env, actor)
    for seed in episode_seeds:
        actor.reseed(seed); reseed_environment(env, seed)
        loop.run_episode()
        trajectories.append(adder.pop(client.version, seed))
    learner.step(Batch.from_trajectories(trajectories, horizon))
    actor.update()                              # next iteration's parameters

Observations of any ``dm_env.Environment`` are fed to agents through
``flatten_observation``: see its docstring for the rule.
"""

import abc
import time
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import dm_env
import numpy as np

# ----------------------------------------------------------------------------
# Observations
# ----------------------------------------------------------------------------


def flatten_observation(observation: Any) -> np.ndarray:
    """Flattens an observation into one float32 vector.

    The rule: a mapping contributes its values in ascending order of their keys
    (so the result does not depend on insertion order), recursively; an array or
    scalar contributes its elements in C order. dm_control suite and composer
    observations (dicts of arrays) and plain arrays all follow it.
    """
    if isinstance(observation, dict):
        # Fast path for the common flat dict of arrays (once per environment step);
        # anything it cannot handle yields a non-numeric dtype and takes the full rule.
        parts = [np.ravel(observation[key]) for key in sorted(observation)]
        if parts:
            flat = np.concatenate(parts)
            if flat.dtype.kind in "biuf":
                return flat.astype(np.float32, copy=False)
    parts = []
    _collect_leaves(observation, parts, ())
    if not parts:
        return np.zeros((0,), np.float32)
    return np.concatenate(parts).astype(np.float32, copy=False)


def _collect_leaves(value, parts, path):
    if isinstance(value, Mapping):
        for key in sorted(value):
            _collect_leaves(value[key], parts, path + (key,))
        return
    array = np.asarray(value)
    if array.dtype.kind not in "biuf":
        where = "observation" + "".join(f"[{key!r}]" for key in path)
        raise ValueError(
            f"{where} has dtype {array.dtype}; only numeric or boolean arrays can be "
            "flattened into an agent's observation"
        )
    parts.append(array.ravel())


def flat_observation_size(observation_spec: Any) -> int:
    """Length of ``flatten_observation``'s output for observations of this spec."""
    if isinstance(observation_spec, Mapping):
        return sum(flat_observation_size(spec) for spec in observation_spec.values())
    return int(np.prod(observation_spec.shape, dtype=np.int64))


def reseed_environment(environment: dm_env.Environment, seed: int) -> bool:
    """Reseeds a dm_control environment's episode randomness in place.

    Returns False for environments whose random state is unknown, so that a
    caller can rebuild them from a seeded factory instead.
    """
    random_state = getattr(environment, "random_state", None)  # composer
    if random_state is None:
        random_state = getattr(getattr(environment, "task", None), "random", None)  # suite
    if not isinstance(random_state, np.random.RandomState):
        return False
    random_state.seed(int(seed) % 2**32)
    return True


def episode_seeds(seed: int, iteration: int, count: int) -> np.ndarray:
    """The seeds of one iteration's episodes: fixed by (seed, iteration) alone.

    Each episode's randomness derives from its own seed, so results do not depend
    on which actor runs it.
    """
    if count <= 0:
        raise ValueError(f"count must be positive, got {count}")
    return np.random.SeedSequence([seed, iteration]).generate_state(count, np.uint32)


# ----------------------------------------------------------------------------
# On-policy data
# ----------------------------------------------------------------------------


class Trajectory(NamedTuple):
    """One episode as the policy saw it.

    Attributes:
      observations: (T + 1, D) policy inputs, including the final observation.
      actions: (T, A) actions as sampled (before clipping to the action spec).
      rewards: (T,) rewards.
      terminated: True if the episode ended with discount 0 (no bootstrap).
      version: parameter version that produced the actions.
      episode_seed: the seed the episode was run from.
      extras: per-episode arrays logged by the actor (e.g. a target pose).
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminated: bool
    version: int
    episode_seed: int
    extras: dict

    @property
    def length(self) -> int:
        return len(self.rewards)


class Batch(NamedTuple):
    """Trajectories padded to a common horizon H, for a fixed-shape jitted update.

    Attributes:
      observations: (N, H + 1, D); row ``lengths[i]`` is episode i's final observation.
      actions: (N, H, A).
      rewards: (N, H).
      mask: (N, H) 1.0 where a step exists.
      lengths: (N,) episode lengths.
      terminated: (N,) float 1.0 where the episode ended with discount 0.
      version: the one parameter version all trajectories came from.
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    mask: np.ndarray
    lengths: np.ndarray
    terminated: np.ndarray
    version: int

    @classmethod
    def from_trajectories(cls, trajectories: Sequence[Trajectory], horizon: int) -> "Batch":
        """Stacks on-policy trajectories; all must share one version and fit the horizon."""
        if not trajectories:
            raise ValueError("cannot build a batch from no trajectories")
        versions = sorted({t.version for t in trajectories})
        if len(versions) != 1:
            raise ValueError(f"on-policy batch mixes parameter versions {versions}")
        longest = max(t.length for t in trajectories)
        if longest > horizon:
            raise ValueError(
                f"an episode has {longest} steps, more than the horizon {horizon}; "
                "raise max_episode_steps in the agent config"
            )
        n = len(trajectories)
        obs_dim = trajectories[0].observations.shape[1]
        act_dim = trajectories[0].actions.shape[1]
        observations = np.zeros((n, horizon + 1, obs_dim), np.float32)
        actions = np.zeros((n, horizon, act_dim), np.float32)
        rewards = np.zeros((n, horizon), np.float32)
        mask = np.zeros((n, horizon), np.float32)
        for i, t in enumerate(trajectories):
            observations[i, : t.length + 1] = t.observations
            actions[i, : t.length] = t.actions
            rewards[i, : t.length] = t.rewards
            mask[i, : t.length] = 1.0
        return cls(
            observations=observations,
            actions=actions,
            rewards=rewards,
            mask=mask,
            lengths=np.array([t.length for t in trajectories], np.int32),
            terminated=np.array([t.terminated for t in trajectories], np.float32),
            version=versions[0],
        )


class Demonstrations(NamedTuple):
    """Expert state-action pairs in the policy's observation format (for DAPG).

    Attributes:
      observations: (K, D) policy observations.
      actions: (K, A) the expert's actions.
    """

    observations: np.ndarray
    actions: np.ndarray

    @classmethod
    def from_trajectories(cls, trajectories: Sequence[Trajectory]) -> "Demonstrations":
        if not trajectories:
            raise ValueError("no demonstration trajectories")
        return cls(
            observations=np.concatenate([t.observations[:-1] for t in trajectories]),
            actions=np.concatenate([t.actions for t in trajectories]),
        )


class TrajectoryAdder:
    """Records one episode step by step (Acme's adder) and hands it on whole."""

    def __init__(self):
        self._clear()

    def _clear(self):
        self._observations, self._actions, self._rewards = [], [], []
        self._terminated = False
        self._extras = {}

    def add_first(self, observation: np.ndarray, extras: Mapping | None = None):
        self._clear()
        self._observations.append(np.asarray(observation, np.float32))
        self._extras = dict(extras or {})

    def add(self, action: np.ndarray, reward: float, discount: float, next_observation):
        if not self._observations:
            raise ValueError("add() before add_first(): no episode is being recorded")
        self._actions.append(np.asarray(action, np.float32))
        self._rewards.append(np.float32(reward or 0.0))
        self._observations.append(np.asarray(next_observation, np.float32))
        self._terminated = discount is not None and float(discount) == 0.0

    def pop(self, version: int, episode_seed: int) -> Trajectory:
        """The recorded episode, tagged; the adder is then empty."""
        if not self._actions:
            raise ValueError("pop() with no recorded steps")
        trajectory = Trajectory(
            observations=np.stack(self._observations),
            actions=np.stack(self._actions),
            rewards=np.array(self._rewards, np.float32),
            terminated=self._terminated,
            version=int(version),
            episode_seed=int(episode_seed),
            extras=self._extras,
        )
        self._clear()
        return trajectory


# ----------------------------------------------------------------------------
# Actors, learners, variables
# ----------------------------------------------------------------------------


class Actor(abc.ABC):
    """Acts in an environment and records what it saw (Acme's ``core.Actor``)."""

    @abc.abstractmethod
    def select_action(self, observation) -> np.ndarray:
        """Samples an action for the environment's (unflattened) observation."""

    @abc.abstractmethod
    def observe_first(self, timestep: dm_env.TimeStep):
        """Sees an episode's first timestep."""

    @abc.abstractmethod
    def observe(self, action: np.ndarray, next_timestep: dm_env.TimeStep):
        """Sees the result of an action."""

    @abc.abstractmethod
    def update(self, wait: bool = False):
        """Pulls the latest parameters from its variable source."""


class EpisodicActor(Actor):
    """An actor whose randomness is fixed per episode, so that any worker can run it."""

    @abc.abstractmethod
    def reseed(self, seed: int):
        """Sets the random state used for the next episode."""


class VariableSource(abc.ABC):
    """Anything that serves named variables (a learner, a broadcast copy)."""

    @abc.abstractmethod
    def get_variables(self, names: Sequence[str]) -> list:
        """The named variables, in order."""


class Learner(VariableSource):
    """Consumes batches and serves parameters (Acme's ``core.Learner``).

    On-policy learners serve ``'version'``: the number of updates made, which
    tags the trajectories that the served parameters produce.
    """

    @abc.abstractmethod
    def step(self, batch: Batch) -> dict:
        """One update from a batch; returns metrics."""

    @abc.abstractmethod
    def save(self, path: str):
        """Writes a checkpoint atomically (temporary file, then rename)."""

    @abc.abstractmethod
    def restore(self, path: str):
        """Loads a checkpoint written by ``save``."""


class StaticVariableSource(VariableSource):
    """Serves the variables last given to it: the copy a remote actor receives."""

    def __init__(self, variables: Mapping | None = None):
        self._variables = dict(variables or {})

    def set(self, variables: Mapping):
        self._variables = dict(variables)

    def get_variables(self, names):
        missing = [name for name in names if name not in self._variables]
        if missing:
            raise ValueError(f"no variables {missing}; have {sorted(self._variables)}")
        return [self._variables[name] for name in names]


class VariableClient:
    """An actor's handle on a variable source; holds a NumPy copy of what it pulled."""

    def __init__(self, source: VariableSource, names: Sequence[str] = ("policy",)):
        self._source = source
        self._names = tuple(names)
        self._variables = None
        self._version = -1

    def update(self, wait: bool = False):
        """Pulls the variables (always synchronously: sources here are local copies)."""
        del wait
        version, *values = self._source.get_variables(("version",) + self._names)
        self._version = int(version)
        self._variables = {
            name: _to_numpy(value) for name, value in zip(self._names, values)
        }

    @property
    def params(self) -> dict:
        if self._variables is None:
            self.update()
        return self._variables

    @property
    def version(self) -> int:
        if self._variables is None:
            self.update()
        return self._version


def _to_numpy(tree):
    if isinstance(tree, Mapping):
        return {key: _to_numpy(value) for key, value in tree.items()}
    return np.asarray(tree)


# ----------------------------------------------------------------------------
# The loop
# ----------------------------------------------------------------------------


class EnvironmentLoop:
    """Runs episodes of an actor in an environment (Acme's ``EnvironmentLoop``)."""

    def __init__(self, environment: dm_env.Environment, actor: Actor):
        self._environment = environment
        self._actor = actor

    def run_episode(self) -> dict:
        """One episode; returns its return, length and steps per second."""
        start = time.perf_counter()
        timestep = self._environment.reset()
        self._actor.observe_first(timestep)
        episode_return, length = 0.0, 0
        while not timestep.last():
            action = self._actor.select_action(timestep.observation)
            timestep = self._environment.step(action)
            self._actor.observe(action, timestep)
            episode_return += float(timestep.reward or 0.0)
            length += 1
        elapsed = time.perf_counter() - start
        return {
            "episode_return": episode_return,
            "episode_length": length,
            "steps_per_second": length / max(elapsed, 1e-9),
        }

    def run(self, num_episodes: int) -> list[dict]:
        return [self.run_episode() for _ in range(num_episodes)]


class EpisodeConditioner(abc.ABC):
    """Conditions an episode at its first timestep; the hook for a T-DRL actor.

    Called once per episode from ``observe_first``. It may change the task (e.g.
    ``env.task.set_target_pose(pose)``, holding the environment it was built
    with) and returns features appended to every observation of the episode,
    plus arrays to log with the trajectory.
    """

    feature_size: int

    @abc.abstractmethod
    def __call__(
        self, timestep: dm_env.TimeStep, rng: np.random.Generator
    ) -> tuple[np.ndarray, dict]:
        """Returns (features of length ``feature_size``, extras to log)."""
