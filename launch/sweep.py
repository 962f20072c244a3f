"""The paper's experiment grid: objects x agent variants x seeds, each trained then evaluated.

    python -m launch.sweep --tasks=all --agents=tdrl,npg --seeds=3            # one after another
    python -m launch.sweep --tasks=all --agents=tdrl,npg --seeds=3 --backend=ray
    python -m launch.sweep --agents=tdrl_dapg,tdrl_dapg_dense,tdrl_dapg_mean_pose --seeds=1

``--agents`` names variants (``config.VARIANTS``): an agent with the settings that
differ from its defaults, e.g. ``tdrl_dapg_dense`` (the dense reward instead of Eq. 6).
Each cell is ``python -m launch.run`` then ``python -m launch.evaluate`` in its own
process, in ``<sweep_dir>/<task>_<variant>_<seed>`` (output in ``train.log``).
Re-running the sweep skips finished cells (evaluated at their final iteration)
and resumes interrupted ones from their checkpoints.
"""

import dataclasses
import json
import os
import subprocess
import sys

from absl import app, flags

from tdrl_suite import tasks
from tdrl_suite.experiments import agent_setup, environments, run_experiment
from tdrl_suite.experiments import config as config_lib

_TASKS = flags.DEFINE_list("tasks", ["all"], "Tasks, or 'all' for the six Relocate objects.")
_AGENTS = flags.DEFINE_list("agents", ["tdrl", "npg"],
                            f"Agent variants among {', '.join(config_lib.VARIANTS)}.")
_SEEDS = flags.DEFINE_integer("seeds", 3, "Seeds 0 .. seeds-1 per task and agent.")
_SWEEP_DIR = flags.DEFINE_string("sweep_dir", os.path.join("runs", "sweep"), "Where the runs go.")
_BACKEND = flags.DEFINE_enum("backend", "local", ["local", "ray"],
                             "local: runs one after another; ray: concurrently as Ray tasks.")
_RAY_ADDRESS = flags.DEFINE_string("ray_address", None, "A Ray cluster to join (default: start one).")
_CPUS_PER_RUN = flags.DEFINE_integer("cpus_per_run", 1, "Ray CPUs reserved per run.")
_EVAL_EPISODES = flags.DEFINE_integer("final_eval_episodes", 100, "Evaluation episodes per run.")
_PRESET = flags.DEFINE_string("preset", "quick", "Preset of every run (see launch.run).")
_RUN_FLAGS = ("env_steps", "num_iterations", "num_episodes", "horizon", "eval_every",
              "eval_episodes", "video_every", "checkpoint_every")
_OVERRIDES = {name: flags.DEFINE_integer(name, None, f"--{name} of every run (default: the preset's).")
              for name in _RUN_FLAGS}


@dataclasses.dataclass(frozen=True)
class Cell:
    """One run of the grid: its workdir and the two commands that produce it."""

    task: str
    agent: str
    seed: int
    workdir: str
    run_args: tuple[str, ...]
    num_iterations: int
    eval_episodes: int

    def finished(self) -> bool:
        """Evaluated with enough episodes at the final iteration."""
        path = os.path.join(self.workdir, run_experiment.EVAL_FILE)
        if not os.path.exists(path):
            return False
        with open(path) as f:
            summary = json.load(f)
        return (summary.get("iteration") == self.num_iterations
                and summary.get("episodes") == self.eval_episodes)

    def commands(self) -> list[list[str]]:
        return [
            [sys.executable, "-m", "launch.run", *self.run_args, f"--workdir={self.workdir}"],
            [sys.executable, "-m", "launch.evaluate", f"--workdir={self.workdir}",
             f"--episodes={self.eval_episodes}"],
        ]


def run_cell(cell: Cell) -> tuple[str, int]:
    """Trains and evaluates one cell; returns (workdir, exit status of the failing command or 0)."""
    os.makedirs(cell.workdir, exist_ok=True)
    with open(os.path.join(cell.workdir, "train.log"), "a") as log:
        for command in cell.commands():
            log.write(f"$ {' '.join(command)}\n")
            log.flush()
            status = subprocess.call(command, stdout=log, stderr=subprocess.STDOUT)
            if status:
                return cell.workdir, status
    return cell.workdir, 0


def make_grid(task_names, agent_names, num_seeds, sweep_dir, preset, overrides,
              eval_episodes) -> list[Cell]:
    """The grid's cells; raises UsageError for an unknown or unavailable name."""
    task_names = list(tasks.ALL_TASKS) if task_names == ["all"] else task_names
    for task in task_names:
        environments.check_task(task)
    for variant in agent_names:
        if variant not in config_lib.VARIANTS:
            raise config_lib.UsageError(
                f"unknown agent {variant!r}; valid agents: {', '.join(config_lib.VARIANTS)}")
    if num_seeds < 1:
        raise config_lib.UsageError(f"--seeds must be at least 1, got {num_seeds}")
    if eval_episodes < 1:
        raise config_lib.UsageError(f"--final_eval_episodes must be at least 1, got {eval_episodes}")
    given = {name: value for name, value in overrides.items() if value is not None}
    cells = []
    for task in task_names:
        for variant in agent_names:
            agent, settings = config_lib.VARIANTS[variant]
            # The config launch.run builds from these flags (seed aside): checks them, and
            # gives the iteration count a finished cell reaches.
            config = config_lib.make_config(task, agent, 0, preset, settings.get("reward"), given, {},
                                            **{k: v for k, v in settings.items() if k != "reward"})
            agent_setup.make_agent(config)
            for seed in range(num_seeds):
                run_args = (f"--task={task}", f"--agent={agent}", f"--seed={seed}",
                            f"--preset={preset}", *(f"--{k}={v}" for k, v in sorted(settings.items())),
                            *(f"--{k}={v}" for k, v in sorted(given.items())))
                seeded = dataclasses.replace(config, seed=seed)
                # Absolute: Ray runs cells from its own working directory.
                workdir = os.path.abspath(os.path.join(sweep_dir, seeded.run_name()))
                cells.append(Cell(task, agent, seed, workdir, run_args,
                                  config.num_iterations, eval_episodes))
    return cells


def run_grid(cells: list[Cell], backend: str, ray_address=None, cpus_per_run: int = 1,
             log=print) -> list[tuple[str, int]]:
    """Runs the unfinished cells; returns (workdir, status) of the failed ones."""
    todo = [cell for cell in cells if not cell.finished()]
    log(f"{len(cells) - len(todo)} of {len(cells)} runs finished; running {len(todo)}")
    if backend == "local":
        outcomes = []
        for cell in todo:
            log(f"running {cell.workdir}")
            outcomes.append(run_cell(cell))
    else:
        import ray

        from tdrl_suite.agents.backends import ray_actors

        if ray_address is not None:
            ray.init(address=ray_address)
        elif not ray.is_initialized():
            ray_actors.init_local_ray()  # Its workers can import this checkout.
        remote = ray.remote(num_cpus=cpus_per_run)(run_cell)
        outcomes = ray.get([remote.remote(cell) for cell in todo])
    for workdir, status in outcomes:
        log(f"{workdir}: {'done' if status == 0 else f'FAILED (exit {status}), see train.log'}")
    return [(workdir, status) for workdir, status in outcomes if status]


def main(argv):
    if len(argv) > 1:
        sys.exit(f"launch.sweep: error: unexpected arguments {argv[1:]}")
    try:
        cells = make_grid(_TASKS.value, _AGENTS.value, _SEEDS.value, _SWEEP_DIR.value, _PRESET.value,
                          {name: holder.value for name, holder in _OVERRIDES.items()},
                          _EVAL_EPISODES.value)
    except config_lib.UsageError as error:
        print(f"launch.sweep: error: {error}", file=sys.stderr)
        sys.exit(2)
    failed = run_grid(cells, _BACKEND.value, _RAY_ADDRESS.value, _CPUS_PER_RUN.value,
                      log=lambda line: print(line, flush=True))
    if failed:
        sys.exit(f"launch.sweep: {len(failed)} runs failed: {', '.join(w for w, _ in failed)}")


if __name__ == "__main__":
    app.run(main)
