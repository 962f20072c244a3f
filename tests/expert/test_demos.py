"""Scripted demonstrations: they solve the tasks, and trajectories round-trip."""

import numpy as np
import pytest

from tdrl_suite import tasks
from tdrl_suite.expert import demos

# Success over 100 seeded episodes (seed 0), measured on 15 Dec 2026 with the implicitfast
# integrator (with Euler: 1.0, 0.98, 0.99, 0.93, 0.95, 0.95).
MEASURED_SUCCESS = {"relocate_apple": 1.0, "relocate_banana": 0.97, "relocate_light_bulb": 1.0,
                    "relocate_camera": 0.93, "relocate_hammer": 0.94, "relocate_bottle": 0.94}


def _success_rate(task_name, num_episodes, seed):
    return float(demos.collect(task_name, num_episodes, seed).success.mean())


@pytest.mark.parametrize("task_name", tasks.ALL_TASKS)
def test_scripted_policy_relocates_the_object_in_7_of_10_episodes(task_name):
    # Ten episodes per task keep the default suite short; the 100-episode figures are
    # in the slow test.
    assert _success_rate(task_name, 10, seed=0) >= 0.7


def test_scripted_policy_relocates_the_apple_every_time():
    assert _success_rate("relocate_apple", 6, seed=1) == 1.0


@pytest.mark.slow
@pytest.mark.parametrize("task_name", tasks.ALL_TASKS)
def test_scripted_policy_succeeds_in_90_percent_of_100_episodes(task_name):
    rate = _success_rate(task_name, 100, seed=0)
    assert rate >= 0.9, f"{rate:.2f}, measured {MEASURED_SUCCESS[task_name]:.2f}"


def test_collect_returns_full_trajectories_that_round_trip(tmp_path):
    first = demos.collect("relocate_bottle", 2, seed=3)
    horizon = tasks.load("relocate_bottle").task.horizon
    assert first.actions.shape == (2, horizon, 30) and first.rewards.shape == (2, horizon)
    assert first.observations["object_position"].shape == (2, horizon + 1, 3)
    assert np.all(np.abs(first.actions) <= 1.0) and np.all(np.isfinite(first.rewards))
    again = demos.collect("relocate_bottle", 2, seed=3)
    np.testing.assert_array_equal(first.actions, again.actions)
    path = tmp_path / "demos.npz"
    first.save(path)
    assert [p.name for p in tmp_path.iterdir()] == ["demos.npz"]
    loaded = demos.Demonstrations.load(path)
    assert loaded.task_name == "relocate_bottle" and loaded.seed == 3
    np.testing.assert_array_equal(loaded.success, first.success)
    for name, value in first.observations.items():
        np.testing.assert_array_equal(loaded.observations[name], value)


def test_bad_inputs_raise_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="valid tasks: relocate_apple"):
        demos.collect("relocate_teapot", 1, seed=0)
    with pytest.raises(ValueError, match="positive integer"):
        demos.collect("relocate_apple", 0, seed=0)
    path = tmp_path / "other.npz"
    np.savez(path, something=np.zeros(2))
    with pytest.raises(ValueError, match="missing fields"):
        demos.Demonstrations.load(path)
    env = tasks.load("relocate_apple", seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        demos.ScriptedPolicy(env)(env.reset())
