"""Agent names to what the run loop needs: the agent config and its per-episode hook.

Every agent here trains with the NPG learner; they differ in reward (see
``config.AGENT_REWARDS``), the episode conditioner (T-DRL's predicted pose) and
demonstrations (DAPG). Only ``npg`` is available until ``tdrl_suite.agents``
provides the T-DRL conditioner and the DAPG learner (issue 6).
"""

import dataclasses
import json
from collections.abc import Callable

from launch.config import RunConfig, UsageError
from tdrl_suite.agents import npg

_UNAVAILABLE = {
    "tdrl": "tdrl_suite.agents exposes no T-DRL episode conditioner (perception + pose prior) yet",
    "tdrl_dapg": "tdrl_suite.agents exposes no T-DRL conditioner or DAPG learner yet",
}


class AgentUnavailable(UsageError):
    """The agent name is valid but its implementation has not landed."""


@dataclasses.dataclass(frozen=True)
class AgentSetup:
    """What ``launch`` builds an agent from.

    Attributes:
      npg_config: the learner's configuration.
      conditioner_factory: picklable ``environment -> EpisodeConditioner``, or None.
    """

    npg_config: npg.NPGConfig
    conditioner_factory: Callable | None = None

    def config_dict(self) -> dict:
        """The agent config as it reads back from JSON (tuples become lists)."""
        return json.loads(json.dumps(dataclasses.asdict(self.npg_config)))


def check_available(agent: str):
    if agent in _UNAVAILABLE:
        raise AgentUnavailable(
            f"agent {agent!r} is not available yet: {_UNAVAILABLE[agent]}; --agent=npg works"
        )


def make_agent(config: RunConfig) -> AgentSetup:
    check_available(config.agent)
    if config.reward == "pose":
        raise UsageError(
            f"--reward=pose needs a per-episode target pose, which agent {config.agent!r} does not "
            "set; use --agent=tdrl, or --reward=sparse or dense")
    return AgentSetup(
        npg.NPGConfig(num_trajectories=config.num_episodes, max_episode_steps=config.horizon)
    )
