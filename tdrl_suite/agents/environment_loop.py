"""The loop that runs an actor's episodes, the per-episode seeds that make them reproducible,
and what a finished episode reports: its success and how near it came."""

import time
from collections.abc import Sequence

import dm_env
import numpy as np

from tdrl_suite.agents import interfaces


class EnvironmentLoop:
    """Runs episodes of an actor in an environment (Acme's ``EnvironmentLoop``).

    ``observers`` (``interfaces.EnvLoopObserver``) see every timestep after the actor,
    e.g. to film the episode.
    """

    def __init__(self, environment: dm_env.Environment, actor: interfaces.Actor,
                 observers: Sequence[interfaces.EnvLoopObserver] = ()):
        self._environment = environment
        self._actor = actor
        self._observers = tuple(observers)

    def run_episode(self) -> dict:
        """One episode; returns its return, length and steps per second."""
        start = time.perf_counter()
        timestep = self._environment.reset()
        self._actor.observe_first(timestep)
        for observer in self._observers:
            observer.observe_first(self._environment, timestep)
        episode_return, length = 0.0, 0
        while not timestep.last():
            action = self._actor.select_action(timestep.observation)
            timestep = self._environment.step(action)
            self._actor.observe(action, timestep)
            episode_return += float(timestep.reward or 0.0)
            length += 1
            for observer in self._observers:
                observer.observe(self._environment, timestep, action)
        elapsed = time.perf_counter() - start
        return {
            "episode_return": episode_return,
            "episode_length": length,
            "steps_per_second": length / max(elapsed, 1e-9),
        }

    def run(self, num_episodes: int) -> list[dict]:
        return [self.run_episode() for _ in range(num_episodes)]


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


def episode_success(environment: dm_env.Environment) -> bool | None:
    """The finished episode's success by the task's own metric; None if it has none."""
    task = getattr(environment, "task", None)
    if hasattr(task, "episode_success"):
        return bool(task.episode_success())
    return None


def episode_progress(environment: dm_env.Environment) -> dict:
    """The finished episode's ``episode_progress`` by its task (Relocate's: highest lift,
    whether it lifted, closest approach to the target); {} if the task has none."""
    task = getattr(environment, "task", None)
    return task.episode_progress() if hasattr(task, "episode_progress") else {}
