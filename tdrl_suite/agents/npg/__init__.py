"""Natural policy gradient (mjrl's NPG) as an actor/learner pair in JAX."""

from tdrl_suite.agents.npg.acting import NPGActor, NPGActorFactory, policy_forward
from tdrl_suite.agents.npg.builder import NPGBuilder, policy_sizes, train
from tdrl_suite.agents.npg.config import NPGConfig
from tdrl_suite.agents.npg.learning import LearnerState, NPGLearner
from tdrl_suite.agents.npg.networks import NPGNetworks, make_networks
