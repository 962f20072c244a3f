"""Agent names to what the run loop needs: the learner config, episode hook and demos.

Every agent trains with the NPG learner; they differ in reward (see
``config.AGENT_REWARDS``), in the episode conditioner (T-DRL's predicted finger
pose, appended to the observation and set as the task's target) and in
demonstrations (DAPG: behaviour cloning, then the demo-augmented gradient).
"""

import dataclasses
import json
import os
from collections.abc import Callable

import numpy as np

from launch import config as config_lib
from launch.config import RunConfig, UsageError
from tdrl_suite import atomic
from tdrl_suite.agents import Demonstrations, npg

DEMONSTRATION_STREAM = 0xDE30  # Separates demonstration seeds from training's (seed, iteration).


@dataclasses.dataclass(frozen=True)
class AgentSetup:
    """What ``launch`` builds an agent from.

    Attributes:
      npg_config: the learner's configuration.
      conditioner_factory: picklable ``environment -> EpisodeConditioner``, or None.
      num_demonstrations: scripted demonstration episodes for DAPG (0: none).
      demonstration_noise: DART noise on the actions executed while recording them
        (standard deviation in the normalised action space; the labels stay clean).
    """

    npg_config: npg.NPGConfig
    conditioner_factory: Callable | None = None
    num_demonstrations: int = 0
    demonstration_noise: float = 0.0

    def config_dict(self) -> dict:
        """The agent config as it reads back from JSON (tuples become lists).

        ``demonstration_noise`` appears only when it is not 0, so workdirs written
        before it existed still read as the same run.
        """
        payload = dict(dataclasses.asdict(self.npg_config), num_demonstrations=self.num_demonstrations)
        if self.demonstration_noise:
            payload["demonstration_noise"] = self.demonstration_noise
        return json.loads(json.dumps(payload))


def make_agent(config: RunConfig) -> AgentSetup:
    """The agent of ``config``."""
    if config.agent != "npg" and config.is_dmc:
        raise UsageError(
            f"agent {config.agent!r} perceives a Relocate object; {config.task!r} has none "
            "(use --agent=npg for dm_control tasks)")
    if config.agent == "npg" and config.reward == "pose":
        raise UsageError(
            "--reward=pose needs a per-episode target pose, which agent 'npg' does not set; "
            "use --agent=tdrl, or --reward=sparse or dense")
    if config.num_demonstrations < 1 and config.agent == "tdrl_dapg":
        raise UsageError(f"--num_demonstrations must be at least 1, got {config.num_demonstrations}")
    npg_config = npg.NPGConfig(num_trajectories=config.num_episodes, max_episode_steps=config.horizon)
    init_log_std = config.init_log_std
    if init_log_std is None and config.agent == "tdrl_dapg":
        init_log_std = config_lib.DAPG_INIT_LOG_STD
    if init_log_std is not None:
        npg_config = dataclasses.replace(npg_config, init_log_std=init_log_std)
    if config.agent == "npg":
        return AgentSetup(npg_config)
    from tdrl_suite.agents import tdrl

    conditioner = tdrl.PoseConditionerFactory(config.task[len("relocate_"):])
    if config.agent != "tdrl_dapg":
        return AgentSetup(npg_config, conditioner)
    npg_config = dataclasses.replace(
        npg_config, bc_epochs=config_lib.DAPG_BC_EPOCHS if config.bc_epochs is None else config.bc_epochs)
    return AgentSetup(npg_config, conditioner, config.num_demonstrations, config.demonstration_noise)


def demonstration_seeds(seed: int, count: int) -> list[int]:
    return [int(s) for s in np.random.SeedSequence([seed, DEMONSTRATION_STREAM]).generate_state(count)]


def load_or_record_demonstrations(setup: AgentSetup, environment_factory, seed: int,
                                  path: str) -> Demonstrations | None:
    """The run's demonstrations: read from ``path``, or recorded by the scripted expert and saved.

    Saving them lets a resumed run rebuild its DAPG learner without re-running the expert.
    """
    if not setup.num_demonstrations:
        return None
    if os.path.exists(path):
        with np.load(path) as data:
            return Demonstrations(data["observations"], data["actions"])
    from tdrl_suite.models import demos

    demonstrations, _ = npg.record_demonstrations(
        environment_factory, demos.ScriptedPolicy,
        demonstration_seeds(seed, setup.num_demonstrations), setup.conditioner_factory,
        action_noise=setup.demonstration_noise)
    with atomic.atomic_open(path) as f:
        np.savez(f, observations=demonstrations.observations, actions=demonstrations.actions)
    return demonstrations
