"""Where episodes run: in-process, in local processes, or on Ray actors."""

from tdrl_suite.agents import workers
from tdrl_suite.agents.backends.base import Sampler

BACKENDS = ("local", "multiprocess", "ray")


def make_sampler(
    backend: str,
    spec: workers.WorkerSpec,
    num_workers: int = 1,
    ray_address: str | None = None,
    start_method: str = "spawn",
) -> Sampler:
    """A sampler for ``backend``; Ray is imported only when chosen."""
    if backend == "local":
        if num_workers != 1:
            raise ValueError(f"the local backend runs one worker, got num_workers={num_workers}")
        from tdrl_suite.agents.backends import local

        return local.LocalSampler(spec)
    if backend == "multiprocess":
        from tdrl_suite.agents.backends import multiprocess

        return multiprocess.MultiprocessSampler(spec, num_workers, start_method=start_method)
    if backend == "ray":
        from tdrl_suite.agents.backends import ray_actors

        return ray_actors.RaySampler(spec, num_workers, address=ray_address)
    raise ValueError(f"unknown backend {backend!r}; valid backends are {BACKENDS}")
