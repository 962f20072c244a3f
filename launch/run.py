"""Trains an agent on a task, with checkpoints, metrics, evaluations and videos.

    python -m launch.run --task=relocate_camera                 # T-DRL + demonstrations, quick preset
    python -m launch.run --task=dmc:cartpole-balance --num_iterations=50
    python -m launch.run --task=relocate_bottle --agent=npg --preset=paper --backend=ray --num_actors=16
    python -m launch.run --task=relocate_apple --agent=tdrl_dapg --config.normalized_step_size=0.02
    python -m launch.run --task=dmc:walker-walk                 # NPG, 300 k steps of 1000-step episodes

Re-running the same command resumes from the newest checkpoint in the workdir.
Flags left unset take the preset's value (``tdrl_suite.experiments.config.preset_values``:
``PRESET_VALUES``, and ``DMC_QUICK_VALUES`` for the quick preset on dm_control tasks); the
learner starts from the agent's recipe (``tdrl_suite.agents.npg.recipe``: ``RECIPES``, and
``DMC_RECIPES`` on dm_control tasks) and every one
of its ``NPGConfig`` fields can be set as ``--config.<field>=<value>`` (or in a ``--flagfile``).
The flags become an ``ExperimentConfig`` (``config.make_config``) that
``tdrl_suite.experiments.run_experiment.run`` trains.
"""

import dataclasses
import re
import sys
import typing

from absl import app, flags

from launch import console
from tdrl_suite.agents.npg import config as npg_config_lib
from tdrl_suite.experiments import checkpointing, config as config_lib, run_experiment



_TASK = flags.DEFINE_string(
    "task", None,
    "A Relocate task (relocate_<object>) or a dm_control suite task as dmc:<domain>-<task>.")
_AGENT = flags.DEFINE_string(
    "agent", None, f"One of {', '.join(config_lib.AGENTS)}; default: tdrl_dapg for Relocate tasks, "
    "npg for dm_control tasks.")
_SEED = flags.DEFINE_integer("seed", 0, "Seeds the learner and every episode.")
_PRESET = flags.DEFINE_string(
    "preset", "quick",
    "quick: 1.5 M environment steps in iterations of 96 x 200 (dm_control: 300 k in 2 x 1000); "
    "paper: 5000 x 200 x 1000.")
_REWARD = flags.DEFINE_string(
    "reward", None, "Relocate reward override (dense, sparse, pose); default: the agent's "
    f"({', '.join(f'{a}: {r}' for a, r in config_lib.AGENT_REWARDS.items())}).")
_POSE_PRIOR = flags.DEFINE_string(
    "pose_prior", "transformer", f"T-DRL's target pose, one of {', '.join(config_lib.POSE_PRIORS)}: "
    "the pose transformer on the perceived affordances, or the mean training pose (an ablation).")
_NUM_ACTORS = flags.DEFINE_integer("num_actors", 1, "Episode workers.")
_BACKEND = flags.DEFINE_string("backend", "local", f"One of {', '.join(config_lib.BACKENDS)}.")
_RAY_ADDRESS = flags.DEFINE_string("ray_address", None, "A Ray cluster to join (default: start one).")
_WORKDIR = flags.DEFINE_string(
    "workdir", None, "Run directory (default ./runs/<task>_<variant>_<seed>, the variant being the "
    "agent unless --reward or --pose_prior differ from its defaults).")
_OVERWRITE = flags.DEFINE_boolean(
    "overwrite", False, "Replace a run with a different config in --workdir.")

_PRESET_FLAG_HELP = {
    "env_steps": "Budget in environment steps, demonstration recording included: sets "
                 "--num_iterations to the most iterations of --num_episodes x --horizon that "
                 "fit (give one of the two).",
    "num_iterations": "Policy updates in all.",
    "num_episodes": "Episodes per iteration.",
    "horizon": "Steps per episode.",
    "eval_every": "Evaluate every this many iterations (0: never).",
    "eval_episodes": "Episodes per evaluation.",
    "video_every": "Write an MP4 every this many iterations (0: never).",
    "checkpoint_every": "Checkpoint every this many iterations.",
}
_PRESETS_FOR_HELP = {**config_lib.PRESET_VALUES, "quick on dm_control": config_lib.DMC_QUICK_VALUES}
_PRESET_FLAGS = {
    name: flags.DEFINE_integer(name, None, text + " Default: " + ", ".join(
        f"{preset} {values[name]}" for preset, values in _PRESETS_FOR_HELP.items()
        if values[name] is not None))
    for name, text in _PRESET_FLAG_HELP.items()
}


def _field_help() -> dict:
    """{field: its sentence} from ``NPGConfig``'s ``Attributes:`` docstring."""
    text = npg_config_lib.NPGConfig.__doc__.split("Attributes:", 1)[1]
    entries = re.findall(r"^      (\w+): (.*?)(?=^      \w+: |\Z)", text, re.S | re.M)
    return {name: " ".join(body.split()) for name, body in entries}


def _define_config_flags() -> dict:
    """One ``--config.<field>`` flag per ``NPGConfig`` field, unset by default."""
    help_text, holders = _field_help(), {}
    for field in dataclasses.fields(npg_config_lib.NPGConfig):
        kind = typing.get_origin(field.type) or field.type
        text = f"NPGConfig.{field.name}: {help_text.get(field.name, '')}"
        name = f"{CONFIG_PREFIX}{field.name}"
        if kind is tuple:
            holders[field.name] = flags.DEFINE_list(name, None, text + " Comma-separated.")
        else:
            define = {bool: flags.DEFINE_boolean, int: flags.DEFINE_integer,
                      float: flags.DEFINE_float, str: flags.DEFINE_string}[kind]
            holders[field.name] = define(name, None, text)
    return holders


CONFIG_PREFIX = "config."
_CONFIG_FLAGS = _define_config_flags()


def parse_flags(argv: list[str]) -> list[str]:
    """absl's parsing, with a misspelt ``--config.<field>`` refused in one line (exit 2)."""
    try:
        return flags.FLAGS(argv)
    except flags.UnrecognizedFlagError as error:
        if not error.flagname.startswith(CONFIG_PREFIX):
            raise
        valid = ", ".join(f.name for f in dataclasses.fields(npg_config_lib.NPGConfig))
        print(f"launch.run: error: unknown config field {error.flagname[len(CONFIG_PREFIX):]!r}; "
              f"valid fields: {valid}", file=sys.stderr)
        sys.exit(2)


def config_from_flags() -> config_lib.ExperimentConfig:
    """The run's config: flags as given, the preset's values for those left unset."""
    if _TASK.value is None:
        from tdrl_suite import tasks

        raise config_lib.UsageError(
            f"--task is required; valid tasks: {', '.join(tasks.ALL_TASKS)}, or dmc:<domain>-<task>")
    return config_lib.make_config(
        _TASK.value, _AGENT.value, _SEED.value, _PRESET.value, _REWARD.value,
        budget={name: holder.value for name, holder in _PRESET_FLAGS.items()},
        npg_settings={name: holder.value for name, holder in _CONFIG_FLAGS.items()
                      if holder.value is not None},
        pose_prior=_POSE_PRIOR.value, num_actors=_NUM_ACTORS.value, backend=_BACKEND.value,
        ray_address=_RAY_ADDRESS.value)


def main(argv):
    console.quiet_unless_verbose()
    if len(argv) > 1:
        sys.exit(f"launch.run: error: unexpected arguments {argv[1:]}; flags look like --name=value")
    try:
        run_config = config_from_flags()
        workdir = _WORKDIR.value or config_lib.default_workdir(run_config)
        last = run_experiment.run(run_config, workdir, overwrite=_OVERWRITE.value,
                                  log=lambda line: print(line, flush=True))
        if last.get("eval_success_rate") is not None:
            print(f"{workdir}: eval success {100 * last['eval_success_rate']:.1f}% over "
                  f"{run_config.eval_episodes} held-out episodes after iteration {int(last['iteration'])} "
                  f"({int(last['total_steps'])} training steps); for the paper's protocol: "
                  f"python -m launch.evaluate --workdir={workdir} --episodes=100", flush=True)
    except (config_lib.UsageError, checkpointing.CheckpointError) as error:
        print(f"launch.run: error: {error}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    app.run(main, flags_parser=parse_flags)
