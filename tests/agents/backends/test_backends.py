"""Backends run the same seeded episodes to the same trajectories, and survive dead actors."""

import contextlib
import os
import signal
import threading
import time

import jax
import numpy as np
import pytest

from tdrl_suite.agents import backends, environment_loop, variable_utils, workers
from tdrl_suite.agents.backends import local
from tdrl_suite.agents.npg import NPGActorFactory, NPGConfig, networks as networks_lib, train

SPEC = workers.WorkerSpec(
    workers.SuiteEnvironmentFactory("cartpole", "balance", time_limit=1.0), NPGActorFactory()
)


def _source(version, seed=0):
    nets = networks_lib.make_networks(5, 1, last_layer_scale=1.0)
    params, _ = networks_lib.init_params(nets, jax.random.PRNGKey(seed))
    return variable_utils.StaticVariableSource({"policy": params, "version": version})


def _assert_same(trajectories, expected):
    assert len(trajectories) == len(expected)
    for got, want in zip(trajectories, expected):
        assert got.episode_seed == want.episode_seed and got.version == want.version
        np.testing.assert_array_equal(got.observations, want.observations)
        np.testing.assert_array_equal(got.actions, want.actions)
        np.testing.assert_array_equal(got.rewards, want.rewards)


def test_unknown_backend_and_start_method_fail():
    with pytest.raises(ValueError, match="valid backends"):
        backends.make_sampler("threads", SPEC)
    with pytest.raises(ValueError, match="fork is unsafe"):
        backends.make_sampler("multiprocess", SPEC, num_workers=2, start_method="fork")


def test_multiprocess_matches_local_and_recovers_from_killed_actor():
    seeds = environment_loop.episode_seeds(0, 0, 6)
    many_seeds = environment_loop.episode_seeds(0, 1, 80)  # Long enough to be mid-collection at the kill.
    first, second = _source(version=0), _source(version=1, seed=1)
    in_process = local.LocalSampler(SPEC)
    expected_first = in_process.collect(first, seeds)
    expected_second = in_process.collect(second, many_seeds)

    with backends.make_sampler("multiprocess", SPEC, num_workers=2) as sampler:
        _assert_same(sampler.collect(first, seeds), expected_first)
        victim = sampler.worker_pids[0]
        killer = threading.Timer(0.2, os.kill, (victim, signal.SIGKILL))
        killer.start()
        start = time.perf_counter()
        trajectories = sampler.collect(second, many_seeds)
        elapsed = time.perf_counter() - start
        killer.join()
        assert elapsed > 0.3, f"collection ended {elapsed:.2f} s in, before the kill at 0.2 s"
        assert sampler.num_failures == 1
        assert victim not in sampler.worker_pids and len(sampler.worker_pids) == 2
        _assert_same(trajectories, expected_second)


def test_worker_errors_surface_with_traceback():
    bad = workers.WorkerSpec(workers.SuiteEnvironmentFactory("cartpole", "no_such_task"), NPGActorFactory())
    with backends.make_sampler("multiprocess", bad, num_workers=1) as sampler:
        with pytest.raises(RuntimeError, match="no_such_task"):
            sampler.collect(_source(0), [0])


@contextlib.contextmanager
def _ray_sampler(num_workers):
    """A Ray sampler of ``num_workers`` actors on a real local cluster of as many CPUs."""
    import ray

    from tdrl_suite.agents.backends import ray_actors

    ray_actors.init_local_ray(num_cpus=num_workers)
    try:
        with backends.make_sampler("ray", SPEC, num_workers=num_workers) as sampler:
            yield sampler
    finally:
        ray.shutdown()


def test_one_ray_actor_on_a_real_local_cluster_matches_local():
    seeds, source = environment_loop.episode_seeds(0, 0, 3), _source(version=0)
    expected = local.LocalSampler(SPEC).collect(source, seeds)
    with _ray_sampler(1) as sampler:
        _assert_same(sampler.collect(source, seeds), expected)
        assert len(sampler.worker_pids) == 1 and os.getpid() not in sampler.worker_pids


@pytest.mark.slow
def test_ray_matches_local_and_recovers_from_killed_actor():
    seeds, source = environment_loop.episode_seeds(0, 0, 6), _source(version=0)
    expected = local.LocalSampler(SPEC).collect(source, seeds)
    with _ray_sampler(2) as sampler:
        _assert_same(sampler.collect(source, seeds), expected)
        os.kill(sampler.worker_pids[0], signal.SIGKILL)
        _assert_same(sampler.collect(source, seeds), expected)
        assert sampler.num_failures >= 1


def test_training_iteration_is_the_same_on_local_and_multiprocess():
    # The shapes of test_training's learner, so the compiled update is shared.
    config = NPGConfig(num_trajectories=20, max_episode_steps=200)
    factory = workers.SuiteEnvironmentFactory("cartpole", "balance", time_limit=2.0)
    results = [
        train(factory, config, num_iterations=1, seed=3, backend=backend,
              num_workers=workers_count)
        for backend, workers_count in (("local", 1), ("multiprocess", 2))
    ]
    (local_learner, local_history), (multi_learner, multi_history) = results
    for key in ("episode_return_mean", "kl", "value_loss_after", "gradient_norm"):
        assert local_history[0][key] == multi_history[0][key], key
    for a, b in zip(jax.tree.leaves(local_learner.state), jax.tree.leaves(multi_learner.state)):
        np.testing.assert_array_equal(a, b)
