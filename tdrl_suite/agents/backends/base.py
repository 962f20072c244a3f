"""The interface every backend implements: run seeded episodes, return trajectories."""

import abc
from collections.abc import Sequence

from tdrl_suite.agents import interfaces, types, variable_utils


class Sampler(abc.ABC):
    """Runs one iteration's seeded episodes on a pool of workers.

    ``collect`` pulls the source's ``policy`` and ``version`` once, hands them to
    every worker and returns the trajectories in the order of the seeds, all
    checked to come from that version.
    """

    @abc.abstractmethod
    def collect(
        self, source: interfaces.VariableSource, episode_seeds: Sequence[int]
    ) -> list[types.Trajectory]:
        """The episodes' trajectories, in seed order."""

    def close(self):
        """Stops the workers."""

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()


def pull_variables(source: interfaces.VariableSource) -> dict:
    """The broadcast copy of a source's variables: NumPy policy and its version."""
    client = variable_utils.VariableClient(source)
    client.update(wait=True)
    return {"policy": client.params["policy"], "version": client.version}


def check_on_policy(trajectory: types.Trajectory, version: int) -> types.Trajectory:
    if trajectory.version != version:
        raise RuntimeError(
            f"worker returned a trajectory from parameter version {trajectory.version} "
            f"while collecting version {version}"
        )
    return trajectory
