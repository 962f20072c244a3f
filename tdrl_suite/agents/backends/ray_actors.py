"""Ray actors as episode workers: a local cluster by default, or join one by address.

Parameters are put in Ray's object store once per iteration and every worker
reads the same object; an actor that dies has its episode re-run by another
and is replaced.
"""

import collections
import logging as std_logging
import os

import ray
from absl import logging

from tdrl_suite.agents import variable_utils, workers
from tdrl_suite.agents.backends import base


class _RayWorker:
    def __init__(self, spec: workers.WorkerSpec):
        self._variables = variable_utils.StaticVariableSource()
        self._worker = workers.EpisodeWorker(spec, self._variables)

    def set_variables(self, variables):
        self._variables.set(variables)

    def run_episode(self, seed):
        return self._worker.run_episode(seed)

    def pid(self):
        return os.getpid()


def init_local_ray(num_cpus: int | None = None):
    """Starts a local Ray cluster whose workers can import this checkout of tdrl_suite."""
    import tdrl_suite

    root = os.path.dirname(os.path.dirname(os.path.abspath(tdrl_suite.__file__)))
    python_path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
    ray.init(
        num_cpus=num_cpus,
        include_dashboard=False,
        runtime_env={"env_vars": {"PYTHONPATH": python_path}},
        # Ray takes a standard logging level: absl's WARNING is -1, which let every DEBUG line through.
        logging_level=std_logging.WARNING,
    )


class RaySampler(base.Sampler):
    """A pool of Ray actors running seeded episodes."""

    def __init__(
        self,
        spec: workers.WorkerSpec,
        num_workers: int,
        address: str | None = None,
        num_cpus_per_worker: float = 1.0,
        max_restarts_per_collect: int | None = None,
    ):
        if num_workers < 1:
            raise ValueError(f"num_workers must be at least 1, got {num_workers}")
        if not ray.is_initialized():
            if address is None:
                init_local_ray()
            else:
                ray.init(address=address)
        self._spec = spec
        self._num_workers = num_workers
        self._remote = ray.remote(num_cpus=num_cpus_per_worker, max_restarts=0)(_RayWorker)
        self._max_restarts = (
            2 * num_workers if max_restarts_per_collect is None else max_restarts_per_collect
        )
        self._workers = [self._remote.remote(spec) for _ in range(num_workers)]
        self.num_failures = 0

    @property
    def worker_pids(self) -> list[int]:
        return ray.get([worker.pid.remote() for worker in self._workers])

    def collect(self, source, episode_seeds):
        variables = base.pull_variables(source)
        version = variables["version"]
        variables_ref = ray.put(variables)
        for worker in self._workers:
            worker.set_variables.remote(variables_ref)  # Runs before its later calls.
        pending = collections.deque(enumerate(int(seed) for seed in episode_seeds))
        idle = collections.deque(self._workers)
        in_flight = {}  # ObjectRef -> (worker, (index, seed))
        results = {}
        restarts = 0
        while len(results) < len(episode_seeds):
            while idle and pending:
                worker, episode = idle.popleft(), pending.popleft()
                in_flight[worker.run_episode.remote(episode[1])] = (worker, episode)
            (done,), _ = ray.wait(list(in_flight), num_returns=1)
            worker, episode = in_flight.pop(done)
            try:
                results[episode[0]] = base.check_on_policy(ray.get(done), version)
                idle.append(worker)
            except ray.exceptions.RayActorError as error:
                self.num_failures += 1
                restarts += 1
                if restarts > self._max_restarts:
                    raise RuntimeError(
                        f"Ray actors died {restarts} times in one collection; giving up"
                    ) from error
                logging.warning("Ray actor died (%s); re-running episode %s", error, episode)
                pending.appendleft(episode)
                self._workers.remove(worker)
                replacement = self._remote.remote(self._spec)
                replacement.set_variables.remote(variables_ref)
                self._workers.append(replacement)
                idle.append(replacement)
        return [results[i] for i in range(len(episode_seeds))]

    def close(self):
        for worker in self._workers:
            ray.kill(worker)
        self._workers = []
