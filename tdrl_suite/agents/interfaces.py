"""Acme-shaped interfaces for actors, learners, variable sources, episode conditioners and
the environment loop's observers.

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

``types`` holds the data, ``variable_utils`` the parameter plumbing, ``environment_loop``
the loop and the episode seeds, ``flattening`` the observations as agents see them.
"""

import abc
from collections.abc import Sequence

import dm_env
import numpy as np

from tdrl_suite.agents import types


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
    def step(self, batch: types.Batch) -> dict:
        """One update from a batch; returns metrics."""

    @abc.abstractmethod
    def save(self, path: str):
        """Writes a checkpoint atomically (temporary file, then rename)."""

    @abc.abstractmethod
    def restore(self, path: str):
        """Loads a checkpoint written by ``save``."""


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


class EnvLoopObserver(abc.ABC):
    """Sees each timestep of an ``EnvironmentLoop`` episode after the actor (Acme's observers)."""

    @abc.abstractmethod
    def observe_first(self, environment: dm_env.Environment, timestep: dm_env.TimeStep):
        """Sees an episode's first timestep."""

    @abc.abstractmethod
    def observe(self, environment: dm_env.Environment, timestep: dm_env.TimeStep,
                action: np.ndarray):
        """Sees the timestep that ``action`` led to."""
