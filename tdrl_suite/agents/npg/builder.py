"""Turns an ``NPGConfig`` into networks, a learner and worker specs; runs training.

Only this module reads the config; the learner and actor receive explicit arguments.
"""

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from tdrl_suite.agents import backends, environment_loop, flattening, types, workers
from tdrl_suite.agents.npg import acting, learning, networks as networks_lib
from tdrl_suite.agents.npg.config import NPGConfig


class NPGBuilder:
    def __init__(self, config: NPGConfig):
        self._config = config

    def make_networks(self, observation_size: int, action_size: int) -> networks_lib.NPGNetworks:
        c = self._config
        return networks_lib.make_networks(
            observation_size,
            action_size,
            policy_hidden_sizes=c.policy_hidden_sizes,
            value_hidden_sizes=c.value_hidden_sizes,
            init_log_std=c.init_log_std,
            last_layer_scale=c.last_layer_scale,
            value_time_features=c.value_time_features,
            weight_init=c.weight_init,
        )

    def make_learner(
        self,
        networks: networks_lib.NPGNetworks,
        seed: int,
        demonstrations: types.Demonstrations | None = None,
        behaviour_clone: bool = True,
    ) -> learning.NPGLearner:
        """An NPG learner; with demonstrations, DAPG: cloned first, then demo-augmented.

        ``behaviour_clone=False`` leaves the clone out, for a learner that a checkpoint
        will overwrite anyway.
        """
        c = self._config
        learner = learning.NPGLearner(
            networks,
            seed=seed,
            update_config=update_config(c, networks.action_size),
            max_kl_factor=c.max_kl_factor,
            demonstrations=demonstrations,
            demo_weight_initial=c.demo_weight_initial,
            demo_weight_decay=c.demo_weight_decay,
        )
        if behaviour_clone and demonstrations is not None and c.bc_epochs > 0:
            learner.behaviour_clone(
                demonstrations,
                epochs=c.bc_epochs,
                batch_size=c.bc_batch_size,
                learning_rate=c.bc_learning_rate,
                standardize=c.bc_standardize_inputs,
                input_std_floor=c.bc_input_std_floor,
                cosine_decay=c.bc_cosine_decay,
            )
        return learner

    def make_worker_spec(
        self,
        environment_factory: workers.EnvironmentFactory,
        conditioner_factory: Callable | None = None,
        seed: int = 0,
    ) -> workers.WorkerSpec:
        return workers.WorkerSpec(
            environment_factory=environment_factory,
            actor_factory=acting.NPGActorFactory(),
            conditioner_factory=conditioner_factory,
            seed=seed,
        )


def update_config(config: NPGConfig, action_size: int) -> learning.UpdateConfig:
    """The update's hyper-parameters out of the agent's config (the horizon is the batch's).

    With ``kl_per_action_dimension`` the step size and damping, given per action dimension,
    become the update's totals (times ``action_size``); the rejection limit follows the step.
    """
    fields = {f.name for f in dataclasses.fields(learning.UpdateConfig)} - {"horizon"}
    values = {name: getattr(config, name) for name in fields}
    if config.kl_per_action_dimension:
        values["normalized_step_size"] *= action_size
        values["fvp_damping"] *= action_size
    return learning.UpdateConfig(horizon=config.max_episode_steps, **values)


def policy_sizes(environment, conditioner_factory: Callable | None = None) -> tuple[int, int]:
    """(observation size, action size) of the policy for this environment."""
    observation_size = flattening.flat_observation_size(environment.observation_spec())
    if conditioner_factory is not None:
        observation_size += conditioner_factory(environment).feature_size
    action_spec = environment.action_spec()
    if len(action_spec.shape) != 1:
        raise ValueError(f"NPG needs a flat action spec, got shape {action_spec.shape}")
    return observation_size, action_spec.shape[0]


# Per-iteration means of the episodes' reports (workers.EpisodeWorker.run_episode): the
# training success, and progress that a policy shows before it ever succeeds.
EPISODE_REPORT_MEANS = {"success": "success_rate", "lifted": "lifted_rate",
                        "max_lift": "mean_max_lift"}


def episode_report_means(trajectories) -> dict:
    """``EPISODE_REPORT_MEANS``' metrics over the batch, for the reports every episode has."""
    return {name: float(np.mean([t.extras[key] for t in trajectories]))
            for key, name in EPISODE_REPORT_MEANS.items()
            if all(key in t.extras for t in trajectories)}


def train(
    environment_factory: workers.EnvironmentFactory,
    config: NPGConfig,
    *,
    num_iterations: int,
    seed: int = 0,
    backend: str = "local",
    num_workers: int = 1,
    conditioner_factory: Callable | None = None,
    ray_address: str | None = None,
    progress_fn: Callable[[dict], None] | None = None,
    learner: learning.NPGLearner | None = None,
    demonstrations: types.Demonstrations | None = None,
):
    """Runs NPG iterations; returns (learner, list of per-iteration metrics).

    Iteration k's episodes are seeded from (seed, learner version), so a run
    restored from a checkpoint continues the same sequence. Pass ``learner`` to
    continue training a restored one, ``demonstrations`` for DAPG.
    """
    builder = NPGBuilder(config)
    if learner is None:
        sizes = policy_sizes(environment_factory(seed), conditioner_factory)
        learner = builder.make_learner(builder.make_networks(*sizes), seed, demonstrations)
    spec = builder.make_worker_spec(environment_factory, conditioner_factory, seed)
    history = []
    with backends.make_sampler(
        backend, spec, num_workers=num_workers, ray_address=ray_address
    ) as sampler:
        for _ in range(num_iterations):
            start = time.perf_counter()
            seeds = environment_loop.episode_seeds(seed, learner.version, config.num_trajectories)
            trajectories = sampler.collect(learner, seeds)
            sampled = time.perf_counter()
            metrics = learner.step(
                types.Batch.from_trajectories(trajectories, config.max_episode_steps)
            )
            metrics.update(
                sampling_seconds=sampled - start,
                update_seconds=time.perf_counter() - sampled,
            )
            metrics.update(episode_report_means(trajectories))
            history.append(metrics)
            if progress_fn is not None:
                progress_fn(metrics)
    return learner, history
