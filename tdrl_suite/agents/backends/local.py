"""The in-process backend: one worker, episodes run in order (tests, debugging)."""

from tdrl_suite.agents import variable_utils, workers
from tdrl_suite.agents.backends import base


class LocalSampler(base.Sampler):
    def __init__(self, spec: workers.WorkerSpec):
        self._variables = variable_utils.StaticVariableSource()
        self._worker = workers.EpisodeWorker(spec, self._variables)

    def collect(self, source, episode_seeds):
        variables = base.pull_variables(source)
        self._variables.set(variables)
        return [
            base.check_on_policy(self._worker.run_episode(seed), variables["version"])
            for seed in episode_seeds
        ]
