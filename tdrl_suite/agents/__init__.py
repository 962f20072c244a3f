"""Acme-style actor/learner interfaces, NPG, and the backends that run actors."""

from tdrl_suite.agents import npg
from tdrl_suite.agents.backends import BACKENDS, Sampler, make_sampler
from tdrl_suite.agents.core import (
    Actor,
    Batch,
    Demonstrations,
    EnvironmentLoop,
    EpisodeConditioner,
    EpisodicActor,
    Learner,
    StaticVariableSource,
    Trajectory,
    TrajectoryAdder,
    VariableClient,
    VariableSource,
    episode_seeds,
    flat_observation_size,
    flatten_observation,
    reseed_environment,
)
from tdrl_suite.agents.workers import (
    EpisodeWorker,
    SuiteEnvironmentFactory,
    TaskEnvironmentFactory,
    WorkerSpec,
)
