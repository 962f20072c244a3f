"""Episode workers on an environment that is not dm_control: rebuilt per seed, any dm_env."""

import dm_env
import numpy as np
from dm_env import specs

from tdrl_suite.agents import environment_loop, flattening, variable_utils, workers
from tdrl_suite.agents.npg import NPGActorFactory, ScriptedActorFactory
from tdrl_suite.expert import demos
from tdrl_suite.tasks import relocate


class RandomWalk(dm_env.Environment):
    """A 1-D walk with array observations whose start is drawn from its own seed.

    It exposes no dm_control random state, so workers must rebuild it per episode.
    """

    def __init__(self, seed):
        self._rng = np.random.default_rng(seed)
        self._position, self._steps = 0.0, 0

    def reset(self):
        self._position, self._steps = self._rng.uniform(-1, 1), 0
        return dm_env.restart(np.array([self._position], np.float32))

    def step(self, action):
        self._position += float(action[0]) + 0.1 * self._rng.standard_normal()
        self._steps += 1
        observation = np.array([self._position], np.float32)
        if abs(self._position) > 3:
            return dm_env.termination(-1.0, observation)
        if self._steps == 20:
            return dm_env.truncation(-abs(self._position), observation)
        return dm_env.transition(-abs(self._position), observation)

    def observation_spec(self):
        return specs.Array((1,), np.float32)

    def action_spec(self):
        return specs.BoundedArray((1,), np.float64, -1.0, 1.0)


def _params(rng, observation_size=1):
    return {"params": {
        "input_mean": np.zeros(observation_size, np.float32),
        "input_std": np.ones(observation_size, np.float32),
        "hidden_0": {"kernel": rng.normal(size=(1, 8)).astype(np.float32),
                     "bias": np.zeros(8, np.float32)},
        "mean": {"kernel": rng.normal(size=(8, 1)).astype(np.float32),
                 "bias": np.zeros(1, np.float32)},
        "log_std": np.zeros(1, np.float32),
    }}


def test_unseedable_environment_is_rebuilt_per_episode_seed():
    assert not environment_loop.reseed_environment(RandomWalk(0), 1)
    source = variable_utils.StaticVariableSource({"policy": _params(np.random.default_rng(0)), "version": 2})
    worker = workers.EpisodeWorker(workers.WorkerSpec(RandomWalk, NPGActorFactory()), source)
    first = worker.run_episode(3)
    worker.run_episode(4)
    again = worker.run_episode(3)
    np.testing.assert_array_equal(again.observations, first.observations)
    np.testing.assert_array_equal(again.actions, first.actions)
    assert first.version == 2 and first.observations.shape[1] == 1
    lengths = [worker.run_episode(seed).length for seed in range(30)]
    assert max(lengths) == 20 and min(lengths) < 20  # Truncated and terminated episodes.
    terminated = [worker.run_episode(seed).terminated for seed in range(30)]
    assert all(t == (n < 20) for t, n in zip(terminated, lengths))


def test_episodes_of_tasks_with_a_success_metric_record_it():
    rng = np.random.default_rng(0)
    params = _params(rng, observation_size=83)
    params["params"]["hidden_0"]["kernel"] = rng.normal(size=(83, 8)).astype(np.float32)
    params["params"]["mean"]["kernel"] = np.zeros((8, 30), np.float32)
    params["params"]["mean"]["bias"] = np.zeros(30, np.float32)
    params["params"]["log_std"] = np.full(30, -3.0, np.float32)
    source = variable_utils.StaticVariableSource({"policy": params, "version": 0})
    spec = workers.WorkerSpec(workers.TaskEnvironmentFactory("relocate_apple"), NPGActorFactory())
    worker = workers.EpisodeWorker(spec, source)
    trajectory = worker.run_episode(5)
    assert trajectory.extras["success"] == worker.environment.task.episode_success()
    assert not trajectory.extras["success"]  # A near-still hand relocates nothing.
    progress = worker.environment.task.episode_progress()
    assert {key: trajectory.extras[key] for key in progress} == progress
    assert not trajectory.extras["lifted"] and trajectory.extras["max_lift"] < relocate.LIFTED_RISE
    walk_source = variable_utils.StaticVariableSource({"policy": _params(rng), "version": 0})
    walk = workers.EpisodeWorker(workers.WorkerSpec(RandomWalk, NPGActorFactory()), walk_source)
    assert not {"success", "lifted", "max_lift"} & set(walk.run_episode(1).extras)


def test_a_successful_episode_is_recorded_as_a_success():
    spec = workers.WorkerSpec(workers.TaskEnvironmentFactory("relocate_apple"),
                              ScriptedActorFactory(demos.ScriptedPolicy))
    worker = workers.EpisodeWorker(spec, variable_utils.StaticVariableSource({"policy": {}, "version": 0}))
    observation_spec = worker.environment.observation_spec()
    start = sum(flattening.flat_observation_size(observation_spec[key])
                for key in sorted(observation_spec) if key < "object_to_target")
    for seed in (5, 6):
        trajectory = worker.run_episode(seed)
        # Success from the recorded observations alone: the object within 10 cm of the
        # target on more than 25 steps.
        distances = np.linalg.norm(trajectory.observations[1:, start:start + 3], axis=1)
        assert np.sum(distances < relocate.GOAL_RADIUS) > relocate.SUCCESS_STEPS
        assert trajectory.extras["success"] is np.True_
        assert trajectory.extras["lifted"] and trajectory.extras["max_lift"] > relocate.LIFTED_RISE
        assert trajectory.extras["min_target_distance"] < relocate.GOAL_RADIUS
