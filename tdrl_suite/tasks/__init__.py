"""Relocate tasks for the ADROIT hand, in the style of `dm_control.suite`.

    env = tdrl_suite.tasks.load("relocate_camera", seed=0, reward="dense")
"""

from tdrl_suite.tasks import joints
from tdrl_suite.tasks.arena import CAMERA_NAMES, PERCEPTION_CAMERA, SIDE_CAMERA, TARGET_SITE_GROUP, TableArena
from tdrl_suite.tasks.environment import LeanEnvironment
from tdrl_suite.tasks.gym_adapter import as_gymnasium
from tdrl_suite.tasks.hand import AdroitHand
from tdrl_suite.tasks.props import OBJECT_NAMES, make_prop
from tdrl_suite.tasks.relocate import Relocate, episode_success
from tdrl_suite.tasks.rewards import REWARD_KINDS, PoseRewardConfig

ALL_TASKS = tuple(f"relocate_{name}" for name in OBJECT_NAMES)


def build_task(name: str, reward: str = "dense", **task_kwargs) -> Relocate:
    """The Relocate task called `name` (one of ALL_TASKS), freshly built."""
    if name not in ALL_TASKS:
        raise ValueError(f"unknown task {name!r}; valid tasks: {', '.join(ALL_TASKS)}")
    return Relocate(AdroitHand(), make_prop(name[len("relocate_"):]), TableArena(),
                    reward=reward, **task_kwargs)


def load(name: str, seed=None, reward: str = "dense", **task_kwargs) -> LeanEnvironment:
    """A composer environment for task `name`, its randomness drawn from `seed`.

    `task_kwargs` go to `Relocate` (e.g. `horizon`, `pose_reward_config`,
    `camera_size`). Camera observables are disabled by default; enable them with
    `env.task.task_observables["perception_depth"].enabled = True` before a reset.
    """
    task = build_task(name, reward=reward, **task_kwargs)
    return LeanEnvironment(task, random_state=seed, strip_singleton_obs_buffer_dim=True)


__all__ = [
    "ALL_TASKS", "CAMERA_NAMES", "OBJECT_NAMES", "PERCEPTION_CAMERA", "REWARD_KINDS", "SIDE_CAMERA",
    "TARGET_SITE_GROUP", "AdroitHand", "LeanEnvironment", "PoseRewardConfig", "Relocate", "TableArena",
    "as_gymnasium", "build_task", "episode_success", "joints", "load", "make_prop",
]
