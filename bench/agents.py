"""Agent throughput: per-step inference, actor loop vs physics, processes, learner vs sampling.

    python -m bench.agents [--task=relocate_apple] [--repeats=5]

1. Per-step policy inference on one observation: the actor's NumPy forward pass
   against the same parameters through a jitted Flax call (dispatch included).
2. Actor loop (EnvironmentLoop + NPGActor + trajectory recording) against the bare
   environment replaying the actor's actions from the same initial states, and
   against raw `mj_step` on the same model, controls and initial states. Blocks alternate and the median per-pair ratio is reported, so
   other load on the machine hurts both sides alike.
3. Episodes/s of the multiprocess backend with 2 actor processes against 1
   (warm pools; same seeds), and raw `mj_step` in 2 processes against 1.
4. One NPG update on a 40k-step batch (after compilation) against the time the
   2-process backend took to sample that batch, and against 1-process sampling.
"""

import multiprocessing
import time

import jax
import mujoco
import numpy as np
from absl import app, flags

from tdrl_suite import tasks
from tdrl_suite.agents import backends, environment_loop, flattening, types, variable_utils, workers
from tdrl_suite.agents.npg import NPGActorFactory, NPGBuilder, NPGConfig, policy_forward

_TASK = flags.DEFINE_string("task", "relocate_apple", "Relocate task to measure.")
_REPEATS = flags.DEFINE_integer("repeats", 5, "Pairs of interleaved blocks.")
_EPISODES = flags.DEFINE_integer("episodes", 3, "Episodes per actor-loop timing block.")
_BATCH_STEPS = flags.DEFINE_integer("batch_steps", 40_000, "Steps in the learner's batch.")


class TaskFactory:
    """Picklable seed -> Relocate environment."""

    def __init__(self, name):
        self.name = name

    def __call__(self, seed):
        return tasks.load(self.name, seed=seed)


def _paired(measured, baseline, repeats):
    """Median times of both sides and the median per-pair ratio baseline/measured."""
    pairs = np.array([(measured(), baseline()) for _ in range(repeats)])
    return np.median(pairs[:, 0]), np.median(pairs[:, 1]), np.median(pairs[:, 1] / pairs[:, 0])


def _time_per_call(fn, calls=2000):
    fn()
    times = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - start) / calls)
    return float(np.median(times))


def _raw_steps(model, controls, n_substeps, qpos=None, qvel=None):
    """Seconds for raw `mj_step` through ``controls`` from (qpos, qvel), default qpos0."""
    data = mujoco.MjData(model)
    if qpos is not None:
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, data)
    start = time.perf_counter()
    for control in controls:
        data.ctrl[:] = control
        mujoco.mj_step(model, data, n_substeps)
    return time.perf_counter() - start


def _raw_worker(args):
    """One process of raw physics: returns its steps/s."""
    name, steps = args
    env = tasks.load(name, seed=0)
    controls = np.random.default_rng(0).uniform(-1, 1, (steps, 30))
    controls = np.array([env.task.action_to_control(a) for a in controls])
    n_substeps = int(round(env.control_timestep() / env.physics.timestep()))
    return steps / _raw_steps(env.physics.model.ptr, controls, n_substeps)


def main(argv):
    del argv
    name, repeats = _TASK.value, _REPEATS.value
    factory = TaskFactory(name)
    env = factory(0)
    horizon = env.task.horizon
    config = NPGConfig(max_episode_steps=horizon, num_trajectories=_BATCH_STEPS.value // horizon)
    builder = NPGBuilder(config)
    obs_size = flattening.flat_observation_size(env.observation_spec())
    act_size = env.action_spec().shape[0]
    networks = builder.make_networks(obs_size, act_size)
    learner = builder.make_learner(networks, seed=0)
    policy = learner.get_variables(["policy"])[0]
    numpy_policy = jax.tree.map(np.asarray, policy)
    print(f"task {name}: horizon {horizon}, observation {obs_size}, action {act_size}")

    # 1. Per-step inference.
    observation = np.zeros(obs_size, np.float32)
    jitted = jax.jit(networks.policy.apply)
    jax_us = 1e6 * _time_per_call(lambda: jax.block_until_ready(jitted(policy, observation)))
    numpy_us = 1e6 * _time_per_call(lambda: policy_forward(numpy_policy, observation))
    print(f"inference per step: jitted JAX {jax_us:.1f} us, NumPy {numpy_us:.1f} us "
          f"({jax_us / numpy_us:.1f}x)")

    # 2. Actor loop against the environment and raw physics.
    source = variable_utils.StaticVariableSource({"policy": numpy_policy, "version": 0})
    spec = workers.WorkerSpec(factory, NPGActorFactory())
    worker = workers.EpisodeWorker(spec, source)
    seeds = range(_EPISODES.value)
    # The bare env and raw physics replay the actor's own (clipped) actions from the
    # same initial states, so all three do the same physics work.
    low, high = env.action_spec().minimum, env.action_spec().maximum
    episodes = [np.clip(worker.run_episode(seed).actions, low, high) for seed in seeds]
    steps = sum(len(actions) for actions in episodes)
    starts, controls = [], []
    for seed, actions in zip(seeds, episodes):
        environment_loop.reseed_environment(env, seed)
        env.reset()
        starts.append((env.physics.data.qpos.copy(), env.physics.data.qvel.copy()))
        controls.append(np.array([env.task.action_to_control(a) for a in actions]))
    n_substeps = int(round(env.control_timestep() / env.physics.timestep()))

    def actor_loop():
        start = time.perf_counter()
        for seed in seeds:
            worker.run_episode(seed)
        return time.perf_counter() - start

    def bare_env():
        start = time.perf_counter()
        for seed, actions in zip(seeds, episodes):
            environment_loop.reseed_environment(env, seed)
            env.reset()
            for action in actions:
                env.step(action)
        return time.perf_counter() - start

    def raw_physics():
        return sum(
            _raw_steps(env.physics.model.ptr, episode_controls, n_substeps, qpos, qvel)
            for (qpos, qvel), episode_controls in zip(starts, controls)
        )

    actor_time, env_time, env_ratio = _paired(actor_loop, bare_env, repeats)
    _, raw_time, raw_ratio = _paired(actor_loop, raw_physics, repeats)
    print(f"actor loop {steps / actor_time:.0f} steps/s; bare env {steps / env_time:.0f}; "
          f"raw mj_step {steps / raw_time:.0f}")
    print(f"actor loop / bare env {env_ratio:.2f}; actor loop / raw physics {raw_ratio:.2f}")

    # 3. Two actor processes against one, in alternating pairs.
    context = multiprocessing.get_context("spawn")
    with context.Pool(2) as pool:
        raw_pairs = [
            (pool.map(_raw_worker, [(name, 2000)])[0],
             sum(pool.map(_raw_worker, [(name, 2000)] * 2)))
            for _ in range(repeats)
        ]
    raw_scaling = np.median([two / one for one, two in raw_pairs])
    print(f"raw physics, 2 processes / 1: {raw_scaling:.2f}")
    seeds = environment_loop.episode_seeds(0, 0, 8)
    with backends.make_sampler("multiprocess", spec, num_workers=1) as single, \
            backends.make_sampler("multiprocess", spec, num_workers=2) as double:
        single.collect(source, seeds[:1])  # Warm: processes built.
        double.collect(source, seeds[:2])

        def timed(sampler):
            start = time.perf_counter()
            sampler.collect(source, seeds)
            return time.perf_counter() - start

        two_time, one_time, speedup = _paired(
            lambda: timed(double), lambda: timed(single), repeats)
    rates = {1: len(seeds) * horizon / one_time, 2: len(seeds) * horizon / two_time}
    print(f"multiprocess backend: 1 process {rates[1]:.0f} steps/s, 2 processes {rates[2]:.0f} "
          f"steps/s, ratio {speedup:.2f} ({speedup / raw_scaling:.2f} of raw physics' scaling)")

    # 4. Learner update against sampling, for a batch of batch_steps.
    batch_seeds = environment_loop.episode_seeds(0, 0, config.num_trajectories)
    with backends.make_sampler("multiprocess", spec, num_workers=2) as sampler:
        sampler.collect(learner, batch_seeds[:2])
        start = time.perf_counter()
        trajectories = sampler.collect(learner, batch_seeds)
        sampling = time.perf_counter() - start
    batch = types.Batch.from_trajectories(trajectories, horizon)
    start = time.perf_counter()
    learner.step(batch)
    first = time.perf_counter() - start
    batch = batch._replace(version=learner.version)
    start = time.perf_counter()
    learner.step(batch)
    update = time.perf_counter() - start
    one_process = batch.mask.sum() / rates[1]
    print(f"{int(batch.mask.sum())}-step batch: sampling {sampling:.1f} s (2 processes), "
          f"update {update:.2f} s (first call with compilation {first:.1f} s)")
    print(f"update / sampling: {update / sampling:.3f} (2 processes), "
          f"{update / one_process:.3f} (1 process, {one_process:.1f} s)")


if __name__ == "__main__":
    app.run(main)
