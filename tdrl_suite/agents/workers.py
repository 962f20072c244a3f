"""An episode worker: the environment, actor and adder one backend process holds.

Every backend runs ``EpisodeWorker.run_episode(seed)`` and nothing else, so a
given episode seed yields the same trajectory whichever backend or process runs it.
"""

import dataclasses
from typing import Callable

import dm_env
import numpy as np

from tdrl_suite.agents import environment_loop, interfaces, types, variable_utils

EnvironmentFactory = Callable[[int], dm_env.Environment]


@dataclasses.dataclass(frozen=True)
class SuiteEnvironmentFactory:
    """Picklable ``seed -> environment`` for a dm_control suite task."""

    domain: str
    task: str
    time_limit: float | None = None

    def __call__(self, seed: int) -> dm_env.Environment:
        from dm_control import suite  # Imported where used: workers may not need it.

        task_kwargs = {"random": int(seed)}
        if self.time_limit is not None:
            task_kwargs["time_limit"] = self.time_limit
        return suite.load(self.domain, self.task, task_kwargs=task_kwargs)


@dataclasses.dataclass(frozen=True)
class TaskEnvironmentFactory:
    """Picklable ``seed -> environment`` for a tdrl_suite Relocate task.

    Attributes:
      name: one of ``tdrl_suite.tasks.ALL_TASKS``.
      reward: 'dense', 'sparse' or 'pose' (T-DRL's Eq. 6; needs a pose conditioner).
      horizon: steps per episode (None: the task's default).
    """

    name: str
    reward: str = "dense"
    horizon: int | None = None

    def __call__(self, seed: int) -> dm_env.Environment:
        from tdrl_suite import tasks

        horizon = {} if self.horizon is None else {"horizon": self.horizon}
        return tasks.load(self.name, seed=int(seed), reward=self.reward, **horizon)


@dataclasses.dataclass(frozen=True)
class WorkerSpec:
    """What a worker needs to build its parts; every field must pickle (spawn, Ray).

    Attributes:
      environment_factory: seed -> dm_env.Environment.
      actor_factory: (environment, variable_client, adder, conditioner) -> EpisodicActor.
      conditioner_factory: environment -> EpisodeConditioner, or None.
      seed: seed of the worker's first environment.
    """

    environment_factory: EnvironmentFactory
    actor_factory: Callable
    conditioner_factory: Callable | None = None
    seed: int = 0


class EpisodeWorker:
    """Runs seeded episodes with parameters pulled from a variable source."""

    def __init__(self, spec: WorkerSpec, source: interfaces.VariableSource):
        self._spec = spec
        self._client = variable_utils.VariableClient(source)
        self._adder = types.TrajectoryAdder()
        self._build(spec.seed)

    def _build(self, seed: int):
        self.environment = self._spec.environment_factory(seed)
        conditioner = None
        if self._spec.conditioner_factory is not None:
            conditioner = self._spec.conditioner_factory(self.environment)
        self.actor = self._spec.actor_factory(
            self.environment, self._client, self._adder, conditioner
        )
        self._loop = environment_loop.EnvironmentLoop(self.environment, self.actor)

    def run_episode(self, episode_seed: int) -> types.Trajectory:
        """One episode from the latest parameters, tagged with their version."""
        if not environment_loop.reseed_environment(self.environment, episode_seed):
            self._build(episode_seed)  # Unknown random state: rebuild from the seed.
        self.actor.reseed(episode_seed)
        self.actor.update(wait=True)
        self._loop.run_episode()
        trajectory = self._adder.pop(self._client.version, episode_seed)
        # Tasks with a success metric and progress measures (our Relocate tasks) report them.
        reports = {key: np.asarray(value) for key, value
                   in environment_loop.episode_progress(self.environment).items()}
        success = environment_loop.episode_success(self.environment)
        if success is not None:
            reports["success"] = np.bool_(success)
        if reports:
            trajectory = trajectory._replace(extras={**trajectory.extras, **reports})
        return trajectory
