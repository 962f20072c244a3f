"""Scripted demonstrations: they solve the tasks, and are recorded reproducibly."""

import numpy as np
import pytest

from tdrl_suite import tasks
from tdrl_suite.agents import TaskEnvironmentFactory, npg
from tdrl_suite.experiments import agent_setup
from tdrl_suite.expert import demos

# Success over the 100 demonstration seeds of training seed 0, measured on 15 Dec 2026,
# the camera's on 17 Dec 2026 with its diagonal grasp and 25-step close (results/README.md,
# 'Scripted expert' and session 10). Other sets of 100 seeds give the hammer up to 0.98:
# the slow test's floor sits below that spread.
MEASURED_SUCCESS = {"relocate_apple": 1.0, "relocate_banana": 0.99, "relocate_light_bulb": 0.99,
                    "relocate_camera": 0.95, "relocate_hammer": 0.88, "relocate_bottle": 0.94}


def _record(task_name, num_episodes, seed):
    """The expert's demonstrations from the seeds a training run of ``seed`` records."""
    demonstrations, _ = npg.record_demonstrations(
        TaskEnvironmentFactory(task_name), demos.ScriptedPolicy,
        agent_setup.demonstration_seeds(seed, num_episodes))
    return demonstrations


@pytest.mark.parametrize("task_name", tasks.ALL_TASKS)
def test_scripted_policy_relocates_the_object_in_5_of_6_episodes(task_name):
    # Six episodes per task keep the default suite short; the 100-episode figures are
    # in the slow test.
    assert _record(task_name, 6, seed=0).success.sum() >= 5


def test_scripted_policy_relocates_the_apple_every_time():
    assert _record("relocate_apple", 6, seed=1).success.all()


@pytest.mark.slow
@pytest.mark.parametrize("task_name", tasks.ALL_TASKS)
def test_scripted_policy_succeeds_in_85_percent_of_100_episodes(task_name):
    rate = _record(task_name, 100, seed=0).success.mean()
    assert rate >= 0.85, f"{rate:.2f}, measured {MEASURED_SUCCESS[task_name]:.2f}"


def test_recorded_episodes_are_whole_bounded_and_reproducible():
    first = _record("relocate_bottle", 2, seed=3)
    horizon = tasks.load("relocate_bottle").task.horizon
    np.testing.assert_array_equal(first.episode_lengths, [horizon, horizon])
    assert first.actions.shape == (2 * horizon, 30) and first.success.shape == (2,)
    assert first.observations.shape[0] == 2 * horizon
    assert np.all(np.abs(first.actions) <= 1.0) and np.all(np.isfinite(first.observations))
    again = _record("relocate_bottle", 2, seed=3)
    np.testing.assert_array_equal(first.actions, again.actions)


def test_acting_before_reset_is_refused():
    env = tasks.load("relocate_apple", seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        demos.ScriptedPolicy(env)(env.reset())
