"""Trains an agent on a task, with checkpoints, metrics, evaluations and videos.

    python -m launch.run --task=relocate_camera                 # T-DRL, quick preset, ./runs/...
    python -m launch.run --task=dmc:cartpole-balance --num_iterations=50
    python -m launch.run --task=relocate_bottle --agent=npg --preset=paper --backend=ray --num_actors=16

Re-running the same command resumes from the newest checkpoint in the workdir.
Flags left unset take the preset's value (``launch.config.PRESET_VALUES``).
"""

import sys

from absl import app, flags

from launch import checkpointing, config as config_lib
from launch import experiment



_TASK = flags.DEFINE_string(
    "task", None,
    "A Relocate task (relocate_<object>) or a dm_control suite task as dmc:<domain>-<task>.")
_AGENT = flags.DEFINE_string(
    "agent", None, f"One of {', '.join(config_lib.AGENTS)}; default: tdrl for Relocate tasks, "
    "npg for dm_control tasks.")
_SEED = flags.DEFINE_integer("seed", 0, "Seeds the learner and every episode.")
_PRESET = flags.DEFINE_string(
    "preset", "quick", "quick: a 2-core run of tens of minutes; paper: 5000 x 200 x 1000.")
_REWARD = flags.DEFINE_string(
    "reward", None, "Relocate reward override (dense, sparse, pose); default: the agent's "
    f"({', '.join(f'{a}: {r}' for a, r in config_lib.AGENT_REWARDS.items())}).")
_NUM_ACTORS = flags.DEFINE_integer("num_actors", 1, "Episode workers.")
_BACKEND = flags.DEFINE_string("backend", "local", f"One of {', '.join(config_lib.BACKENDS)}.")
_RAY_ADDRESS = flags.DEFINE_string("ray_address", None, "A Ray cluster to join (default: start one).")
_WORKDIR = flags.DEFINE_string(
    "workdir", None, "Run directory (default ./runs/<task>_<agent>_<seed>).")
_NUM_DEMONSTRATIONS = flags.DEFINE_integer(
    "num_demonstrations", config_lib.DAPG_NUM_DEMONSTRATIONS,
    "Scripted demonstration episodes for --agent=tdrl_dapg.")
_DEMONSTRATION_NOISE = flags.DEFINE_float(
    "demonstration_noise", config_lib.DAPG_DEMONSTRATION_NOISE, "DART: std of the Gaussian noise on the actions executed while "
    "recording --agent=tdrl_dapg's demonstrations, in the [-1, 1] action space (labels stay clean).")
_BC_EPOCHS = flags.DEFINE_integer(
    "bc_epochs", None, f"Behaviour-cloning epochs of --agent=tdrl_dapg (default {config_lib.DAPG_BC_EPOCHS}).")
_INIT_LOG_STD = flags.DEFINE_float(
    "init_log_std", None, "The policy's initial log standard deviation (default: "
    f"{config_lib.DAPG_INIT_LOG_STD} for --agent=tdrl_dapg, 0 otherwise).")
_OVERWRITE = flags.DEFINE_boolean(
    "overwrite", False, "Replace a run with a different config in --workdir.")

_PRESET_FLAG_HELP = {
    "num_iterations": "Policy updates in all.",
    "num_episodes": "Episodes per iteration.",
    "horizon": "Steps per episode.",
    "eval_every": "Evaluate every this many iterations (0: never).",
    "eval_episodes": "Episodes per evaluation.",
    "video_every": "Write an MP4 every this many iterations (0: never).",
    "checkpoint_every": "Checkpoint every this many iterations.",
}
_PRESET_FLAGS = {
    name: flags.DEFINE_integer(name, None, text + " Default: " + ", ".join(
        f"{preset} {values[name]}" for preset, values in config_lib.PRESET_VALUES.items()))
    for name, text in _PRESET_FLAG_HELP.items()
}


def run_config_from_flags() -> config_lib.RunConfig:
    """The run's config: flags as given, the preset's values for those left unset."""
    if _TASK.value is None:
        from tdrl_suite import tasks

        raise config_lib.UsageError(
            f"--task is required; valid tasks: {', '.join(tasks.ALL_TASKS)}, or dmc:<domain>-<task>")
    if _PRESET.value not in config_lib.PRESETS:
        raise config_lib.UsageError(
            f"unknown preset {_PRESET.value!r}; valid presets: {', '.join(config_lib.PRESETS)}")
    preset = config_lib.PRESET_VALUES[_PRESET.value]
    values = {name: preset[name] if holder.value is None else holder.value
              for name, holder in _PRESET_FLAGS.items()}
    is_dmc = _TASK.value.startswith(config_lib.DMC_PREFIX)
    agent = _AGENT.value or ("npg" if is_dmc else "tdrl")
    reward = _REWARD.value
    if reward is None and not is_dmc:
        reward = config_lib.AGENT_REWARDS.get(agent)
    return config_lib.RunConfig(
        task=_TASK.value, agent=agent, seed=_SEED.value, reward=reward,
        num_actors=_NUM_ACTORS.value, backend=_BACKEND.value, ray_address=_RAY_ADDRESS.value,
        num_demonstrations=_NUM_DEMONSTRATIONS.value,
        demonstration_noise=_DEMONSTRATION_NOISE.value, bc_epochs=_BC_EPOCHS.value,
        init_log_std=_INIT_LOG_STD.value,
        preset=_PRESET.value, **values)


def main(argv):
    if len(argv) > 1:
        sys.exit(f"launch.run: error: unexpected arguments {argv[1:]}; flags look like --name=value")
    try:
        run_config = run_config_from_flags()
        workdir = _WORKDIR.value or config_lib.default_workdir(run_config)
        experiment.run(run_config, workdir, overwrite=_OVERWRITE.value,
                       log=lambda line: print(line, flush=True))
    except (config_lib.UsageError, checkpointing.CheckpointError) as error:
        print(f"launch.run: error: {error}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    app.run(main)
