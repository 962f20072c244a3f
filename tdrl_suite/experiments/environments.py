"""Task names to picklable environment factories.

Two kinds of task: the Relocate tasks of ``tdrl_suite.tasks`` (with a success
metric and a side camera) and dm_control suite tasks named ``dmc:<domain>-<task>``
(no success metric).
"""

from tdrl_suite import tasks
from tdrl_suite.agents import SuiteEnvironmentFactory, TaskEnvironmentFactory
from tdrl_suite.experiments.config import DMC_PREFIX, UsageError


def check_task(task: str):
    """Raises UsageError naming the valid tasks unless ``task`` can be loaded."""
    if task.startswith(DMC_PREFIX):
        from dm_control import suite

        pair = tuple(task[len(DMC_PREFIX):].split("-", 1))
        if pair not in suite.ALL_TASKS:
            valid = ", ".join(f"{DMC_PREFIX}{d}-{t}" for d, t in suite.ALL_TASKS)
            raise UsageError(f"unknown dm_control task {task!r}; valid ones: {valid}")
    elif task not in tasks.ALL_TASKS:
        raise UsageError(
            f"unknown task {task!r}; valid tasks: {', '.join(tasks.ALL_TASKS)}, "
            f"or a dm_control suite task as {DMC_PREFIX}<domain>-<task> (e.g. dmc:cartpole-balance)"
        )


def check_reward(task: str, reward: str | None):
    if task.startswith(DMC_PREFIX):
        if reward is not None:
            raise UsageError(f"--reward does not apply to dm_control task {task!r}; leave it unset")
    elif reward not in tasks.REWARD_KINDS:
        raise UsageError(f"unknown reward {reward!r}; valid rewards: {', '.join(tasks.REWARD_KINDS)}")


def make_environment_factory(task: str, reward: str | None, horizon: int):
    """A picklable ``seed -> environment`` whose episodes last exactly ``horizon`` steps."""
    check_task(task)
    check_reward(task, reward)
    if not task.startswith(DMC_PREFIX):
        return TaskEnvironmentFactory(task, reward, horizon)
    domain, name = task[len(DMC_PREFIX):].split("-", 1)
    control_timestep = SuiteEnvironmentFactory(domain, name)(0).control_timestep()
    # The suite ends an episode once step_count >= time_limit / control_timestep;
    # half a step of slack keeps float rounding from adding a step.
    return SuiteEnvironmentFactory(domain, name, time_limit=(horizon - 0.5) * control_timestep)

