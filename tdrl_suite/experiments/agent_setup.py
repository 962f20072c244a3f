"""Agent names to what the run loop needs: the learner config, episode hook and demos.

Every agent trains with the NPG learner; they differ in reward (see
``config.AGENT_REWARDS``), in the episode conditioner (T-DRL's predicted finger
pose, appended to the observation and set as the task's target) and in
demonstrations (DAPG: behaviour cloning, then the demo-augmented gradient); with
``observe_expert_plan`` the policy also observes the scripted expert's grasp plan.
"""

import dataclasses
import os
from collections.abc import Callable

import numpy as np

from tdrl_suite.experiments.config import ExperimentConfig, UsageError
from tdrl_suite.agents import Demonstrations, conditioning, npg

DEMONSTRATION_STREAM = 0xDE30  # Separates demonstration seeds from training's (seed, iteration).


@dataclasses.dataclass(frozen=True)
class AgentSetup:
    """What an experiment builds its agent from.

    Attributes:
      npg_config: the learner's configuration (demonstration settings included).
      conditioner_factory: picklable ``environment -> EpisodeConditioner``, or None.
    """

    npg_config: npg.NPGConfig
    conditioner_factory: Callable | None = None


def make_agent(config: ExperimentConfig, pose_data_dir: str | None = None) -> AgentSetup:
    """The agent of ``config``; its pose conditioner reads the grasp library and pose prior
    in ``pose_data_dir`` (``tdrl.POSE_DATA_FILES``; None: the package's)."""
    if config.agent == "npg" and config.reward == "pose":
        raise UsageError(
            "--reward=pose needs a per-episode target pose, which agent 'npg' does not set; "
            "use --agent=tdrl, or --reward=sparse or dense")
    factories = []
    if config.agent != "npg":
        from tdrl_suite.agents import tdrl

        paths = tdrl.pose_data_paths(pose_data_dir)
        factories.append(tdrl.PoseConditionerFactory(config.task[len("relocate_"):],
                                                     pose_prior=config.pose_prior, **paths))
    if config.npg.observe_expert_plan:
        if config.is_dmc:
            raise UsageError(f"--config.observe_expert_plan needs a Relocate task's scripted "
                             f"expert; {config.task!r} has none")
        factories.append(conditioning.ExpertPlanConditioner)
    if len(factories) > 1:
        return AgentSetup(config.npg, conditioning.ConcatenatedConditionerFactory(tuple(factories)))
    return AgentSetup(config.npg, factories[0] if factories else None)


def demonstration_seeds(seed: int, count: int) -> list[int]:
    return [int(s) for s in np.random.SeedSequence([seed, DEMONSTRATION_STREAM]).generate_state(count)]


def load_or_record_demonstrations(setup: AgentSetup, environment_factory,
                                  run_config: ExperimentConfig, path: str) -> Demonstrations | None:
    """The run's demonstrations: read from ``path``, or recorded by the scripted expert and saved.

    Saving them lets a resumed run rebuild its DAPG learner without re-running the expert.
    The expert's episodes run on the run's own backend and workers.
    """
    npg_config = setup.npg_config
    if not npg_config.num_demonstrations:
        return None
    if os.path.exists(path):
        demonstrations = Demonstrations.load(path)
    else:
        from tdrl_suite.expert import demos

        demonstrations, _ = npg.record_demonstrations(
            environment_factory, demos.ScriptedPolicy,
            demonstration_seeds(run_config.seed, npg_config.num_demonstrations),
            setup.conditioner_factory, action_noise=npg_config.demonstration_noise,
            backend=run_config.backend, num_workers=run_config.num_actors,
            ray_address=run_config.ray_address)
        demonstrations.save(path)
    return demonstrations
