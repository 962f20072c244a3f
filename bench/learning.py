"""Learning: this project's NPG against sb3-contrib's TRPO on dm_control suite tasks.

    python -m bench.learning [--tasks=cartpole-swingup,walker-walk,cheetah-run] [--seeds=0,1,2]
        [--env_steps=300000] [--jobs=2] [--out=runs/bench_learning]

For each task and seed, trains NPG with ``launch.run --agent=npg`` and its dm_control
defaults (``npg.DMC_NPG``, 64-64 policy and value nets, the suite's own 1000-step episodes)
and TRPO with ``bench/trpo_reference.py`` (64-64 too) in the interpreter
``--reference_python`` (its install command is in ``bench/README.md``), at the same budget
of environment steps. Both evaluate their
deterministic policy about every ``--eval_every`` steps and at the end. Prints each seed's
final deterministic return for both learners, their means with standard errors over seeds, and
the ratio of the means (NPG / TRPO) with its standard error (first-order, from the two means'),
draws ``<out>/learning_curves.png`` (mean and one standard deviation over seeds against
environment steps), and prints one JSON object as its last line:
``{"ratio": {task: r}, "ratio_standard_error": {task: s}, "npg": {task: [returns]},
"trpo": {task: [returns]}, "env_steps": N}``.
Runs already complete in ``--out`` are read, not retrained.
"""

import concurrent.futures
import json
import os
import subprocess
import sys

import numpy as np
from absl import app, flags
from matplotlib.figure import Figure

from tdrl_suite.experiments import config, metrics

REPOSITORY = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LEARNERS = {"npg": ("NPG (tdrl_suite)", "tab:blue"), "trpo": ("TRPO (sb3-contrib)", "tab:orange")}
HORIZON = config.DMC_QUICK_VALUES["horizon"]  # The suite's time limit, as TRPO's episodes run.

_TASKS = flags.DEFINE_list(
    "tasks", ["cartpole-swingup", "walker-walk", "cheetah-run"],
    "dm_control suite tasks as <domain>-<task>.")
_SEEDS = flags.DEFINE_list("seeds", ["0", "1", "2"], "Training seeds, for both learners.")
_ENV_STEPS = flags.DEFINE_integer("env_steps", 300_000, "Budget in environment steps per training.")
_EVAL_EVERY = flags.DEFINE_integer(
    "eval_every", 30_000, "Evaluate about every this many environment steps (and at the end).")
_EVAL_EPISODES = flags.DEFINE_integer("eval_episodes", 10, "Episodes per evaluation.")
_NUM_EPISODES = flags.DEFINE_integer(
    "num_episodes", None, "NPG's episodes per iteration (default: launch.run's for dm_control tasks, "
    f"{config.DMC_QUICK_VALUES['num_episodes']}).")
_NPG_FLAGS = flags.DEFINE_multi_string(
    "npg_flag", [], "An extra launch.run flag for NPG, e.g. --npg_flag=--config.normalized_step_size=0.1.")
_TRPO_KWARGS = flags.DEFINE_string(
    "trpo_kwargs", "{}", "JSON object of TRPO arguments over sb3-contrib's defaults.")
_REFERENCE_PYTHON = flags.DEFINE_string(
    "reference_python", os.path.join(REPOSITORY, ".venv-bench", "bin", "python"),
    "Interpreter with sb3-contrib installed (see bench/README.md).")
_OUT = flags.DEFINE_string("out", "runs/bench_learning", "Directory of the runs, logs and plot.")
_JOBS = flags.DEFINE_integer("jobs", 2, "Trainings run at a time.")


def npg_command(task: str, seed: int, workdir: str) -> list[str]:
    num_episodes = _NUM_EPISODES.value or config.DMC_QUICK_VALUES["num_episodes"]
    batch_steps = num_episodes * HORIZON
    return [sys.executable, "-m", "launch.run", f"--task=dmc:{task}", "--agent=npg",
            f"--env_steps={_ENV_STEPS.value}", f"--horizon={HORIZON}",
            f"--num_episodes={num_episodes}", f"--seed={seed}", f"--workdir={workdir}",
            "--video_every=0", f"--eval_every={max(1, _EVAL_EVERY.value // batch_steps)}",
            f"--eval_episodes={_EVAL_EPISODES.value}", *_NPG_FLAGS.value]


def trpo_command(task: str, seed: int, path: str) -> list[str]:
    return [_REFERENCE_PYTHON.value, os.path.join(REPOSITORY, "bench", "trpo_reference.py"),
            f"--task={task}", f"--seed={seed}", f"--env_steps={_ENV_STEPS.value}",
            f"--eval_every={_EVAL_EVERY.value}", f"--eval_episodes={_EVAL_EPISODES.value}",
            f"--trpo_kwargs={_TRPO_KWARGS.value}", f"--out={path}"]


def npg_curve(workdir: str) -> list[tuple[int, float]]:
    """(environment steps, deterministic eval return) from the run's metrics.csv."""
    rows = metrics.read_metrics(os.path.join(workdir, metrics.METRICS_FILE))
    return [(int(r["total_steps"]), r["eval_return_mean"]) for r in rows
            if r["eval_return_mean"] is not None]


def trpo_curve(path: str) -> list[tuple[int, float]]:
    with open(path) as f:
        return [tuple(point) for point in json.load(f)["curve"]]


def trpo_is_complete(path: str) -> bool:
    """Whether ``path`` holds a finished TRPO run with this bench's settings."""
    if not os.path.exists(path):
        return False
    with open(path) as f:
        return json.load(f)["settings"] == {
            "env_steps": _ENV_STEPS.value, "eval_every": _EVAL_EVERY.value,
            "eval_episodes": _EVAL_EPISODES.value, "trpo_kwargs": json.loads(_TRPO_KWARGS.value)}


def mean_and_standard_error(values: list[float]) -> tuple[float, float]:
    """Mean over seeds and its standard error (0 for a single seed)."""
    values = np.asarray(values, dtype=float)
    spread = values.std(ddof=1) / np.sqrt(len(values)) if len(values) > 1 else 0.0
    return float(values.mean()), float(spread)


def ratio_and_standard_error(npg: list[float], trpo: list[float]) -> tuple[float | None, float | None]:
    """mean(npg) / mean(trpo) and its first-order standard error (the two means independent);
    both None where TRPO's mean is 0."""
    (npg_mean, npg_se), (trpo_mean, trpo_se) = map(mean_and_standard_error, (npg, trpo))
    if not trpo_mean:
        return None, None
    spread = float(np.hypot(npg_se, npg_mean * trpo_se / trpo_mean)) / abs(trpo_mean)
    return npg_mean / trpo_mean, spread


def run_logged(name: str, command: list[str], log_path: str) -> str | None:
    """Runs ``command`` from the repository root, its output into ``log_path``; None or the failure."""
    print(f"start {name}: {' '.join(command)}", flush=True)
    with open(log_path, "a") as log:  # A resumed run keeps its earlier output.
        returncode = subprocess.run(command, cwd=REPOSITORY, stdout=log, stderr=subprocess.STDOUT).returncode
    print(f"{'done' if not returncode else 'FAILED'} {name}", flush=True)
    return f"{name}: exit {returncode}, see {log_path}" if returncode else None


def plot(curves: dict, path: str):
    """One panel per task: mean and one standard deviation over seeds, per learner."""
    tasks = list(curves)
    figure = Figure(figsize=(4.5 * len(tasks), 3.6), layout="tight")
    axes = figure.subplots(1, len(tasks), squeeze=False)
    for axis, task in zip(axes[0], tasks):
        for learner, (label, color) in LEARNERS.items():
            runs = curves[task][learner]
            length = min(len(run) for run in runs)
            points = np.array([run[:length] for run in runs], dtype=float)  # seeds x evals x 2
            steps, returns = points[0, :, 0], points[:, :, 1]
            mean, std = returns.mean(axis=0), returns.std(axis=0)
            axis.plot(steps, mean, color=color, marker="o", markersize=3, label=label)
            axis.fill_between(steps, mean - std, mean + std, color=color, alpha=0.2)
        axis.set_title(f"{task} ({len(curves[task]['npg'])} seeds)")
        axis.set_xlabel("environment steps")
        axis.grid(alpha=0.3)
    axes[0][0].set_ylabel("deterministic eval return")
    axes[0][0].legend(loc="best")
    figure.savefig(path, dpi=120)


def main(argv):
    del argv
    if not os.path.exists(_REFERENCE_PYTHON.value):
        raise app.UsageError(f"--reference_python={_REFERENCE_PYTHON.value} does not exist; "
                             "install the reference environment as bench/README.md says")
    out = os.path.abspath(_OUT.value)
    seeds = [int(seed) for seed in _SEEDS.value]
    runs, jobs = {}, []
    for task in _TASKS.value:
        for seed in seeds:
            workdir = os.path.join(out, "npg", f"{task}_{seed}")
            trpo_path = os.path.join(out, "trpo", f"{task}_{seed}.json")
            runs[task, seed] = workdir, trpo_path
            # launch.run itself resumes, or returns at once when the run is complete.
            jobs.append((f"npg {task} seed {seed}", npg_command(task, seed, workdir), workdir + ".log"))
            if not trpo_is_complete(trpo_path):
                jobs.append((f"trpo {task} seed {seed}", trpo_command(task, seed, trpo_path),
                             trpo_path[:-len(".json")] + ".log"))
    os.makedirs(os.path.join(out, "npg"), exist_ok=True)
    os.makedirs(os.path.join(out, "trpo"), exist_ok=True)
    with concurrent.futures.ThreadPoolExecutor(_JOBS.value) as pool:
        failures = [failure for failure in pool.map(lambda job: run_logged(*job), jobs) if failure]
    if failures:  # The finished runs stay in --out; a rerun trains only the rest.
        sys.exit("failed trainings:\n" + "\n".join(failures))

    curves, summary = {}, {"ratio": {}, "ratio_standard_error": {}, "npg": {}, "trpo": {},
                           "env_steps": _ENV_STEPS.value}
    for task in _TASKS.value:
        curves[task] = {"npg": [npg_curve(runs[task, s][0]) for s in seeds],
                        "trpo": [trpo_curve(runs[task, s][1]) for s in seeds]}
        print(task)
        for learner in LEARNERS:
            finals = [curve[-1][1] for curve in curves[task][learner]]
            steps = sorted({curve[-1][0] for curve in curves[task][learner]})
            summary[learner][task] = finals
            mean, standard_error = mean_and_standard_error(finals)
            print(f"  {learner:4s} " + "  ".join(f"seed {s}: {r:7.1f}" for s, r in zip(seeds, finals))
                  + f"  mean {mean:7.1f} ± {standard_error:5.1f} s.e."
                  + f"  (after {', '.join(map(str, steps))} env steps)")
        ratio, spread = ratio_and_standard_error(summary["npg"][task], summary["trpo"][task])
        summary["ratio"][task], summary["ratio_standard_error"][task] = ratio, spread
        print("  ratio of means NPG / TRPO: "
              + ("undefined" if ratio is None else f"{ratio:.2f} ± {spread:.2f} s.e."))
    plot(curves, os.path.join(out, "learning_curves.png"))
    print(f"wrote {os.path.join(out, 'learning_curves.png')}")
    print(json.dumps(summary))


if __name__ == "__main__":
    app.run(main)
