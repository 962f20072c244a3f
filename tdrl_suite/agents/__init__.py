"""Acme-style actor/learner interfaces, NPG, and the backends that run actors."""

from tdrl_suite.agents import npg
from tdrl_suite.agents.backends import BACKENDS, Sampler, make_sampler
from tdrl_suite.agents.environment_loop import (
    EnvironmentLoop,
    episode_progress,
    episode_seeds,
    episode_success,
    reseed_environment,
)
from tdrl_suite.agents.flattening import flat_observation_size, flatten_observation
from tdrl_suite.agents.interfaces import (
    Actor,
    EnvLoopObserver,
    EpisodeConditioner,
    EpisodicActor,
    Learner,
    VariableSource,
)
from tdrl_suite.agents.types import Batch, Demonstrations, Trajectory, TrajectoryAdder
from tdrl_suite.agents.variable_utils import StaticVariableSource, VariableClient
from tdrl_suite.agents.workers import (
    EpisodeWorker,
    SuiteEnvironmentFactory,
    TaskEnvironmentFactory,
    WorkerSpec,
)
