"""One training run in a workdir: build, resume, train, checkpoint, evaluate, film;
and the final evaluation of its newest checkpoint.

Re-running the same config in the same workdir resumes from the newest
checkpoint: learner parameters, value optimizer and RNG key come back through
``Learner.save``/``restore``, and episode seeds derive from (seed, iteration),
so the resumed run continues the same sequence. NPG keeps no observation
normaliser (the value inputs are clipped, not normalised), so there is none to save.
"""

import csv
import dataclasses
import os
import shutil
import time
from collections.abc import Callable

from tdrl_suite import atomic
from tdrl_suite.agents import npg
from tdrl_suite.experiments import agent_setup, checkpointing, environments, evaluation, metrics
from tdrl_suite.experiments import config as config_lib

CHECKPOINT_DIR = "checkpoints"
VIDEO_DIR = "videos"
DEMONSTRATIONS_FILE = "demonstrations.npz"
EVAL_FILE = "eval.json"
EPISODES_FILE = "eval_episodes.csv"
EVAL_VIDEO_FILE = "eval.mp4"
RUN_FILES = (config_lib.CONFIG_FILE, metrics.METRICS_FILE, metrics.TENSORBOARD_DIR,
             CHECKPOINT_DIR, VIDEO_DIR, DEMONSTRATIONS_FILE, EVAL_FILE, EPISODES_FILE,
             EVAL_VIDEO_FILE)
TRAINING_EVALUATION_STREAM = 2**32 - 1  # evaluate_workdir draws from streams 0, 1, ... (its seed).


class WorkdirConflict(config_lib.UsageError):
    """The workdir holds a run with a different config."""


def prepare_workdir(workdir: str, run_config: config_lib.ExperimentConfig, overwrite: bool):
    """Refuses a workdir holding a different run (unless ``overwrite``); writes the config."""
    if os.path.exists(os.path.join(workdir, config_lib.CONFIG_FILE)):
        saved = config_lib.load_config(workdir)
        differences = config_lib.config_differences(
            saved, (run_config, config_lib.agent_config_dict(run_config)))
        if differences and not overwrite:
            raise WorkdirConflict(
                f"workdir {workdir!r} holds a run with a different config "
                f"({'; '.join(differences)}); pass --overwrite to replace it or pick another --workdir"
            )
    if overwrite:
        for name in RUN_FILES:
            path = os.path.join(workdir, name)
            if os.path.isdir(path):
                shutil.rmtree(path)
            elif os.path.exists(path):
                os.remove(path)
    os.makedirs(workdir, exist_ok=True)
    config_lib.save_config(workdir, run_config)


def build_learner(run_config: config_lib.ExperimentConfig, setup: agent_setup.AgentSetup,
                  environment_factory, demonstrations=None, behaviour_clone: bool = True):
    """A freshly initialised learner for the run (restore a checkpoint into it to resume).

    With demonstrations it is a DAPG learner, behaviour-cloned at construction unless
    ``behaviour_clone`` is False (a resumed run's checkpoint holds the cloned policy).
    """
    builder = npg.NPGBuilder(setup.npg_config)
    sizes = npg.policy_sizes(environment_factory(run_config.seed), setup.conditioner_factory)
    return builder.make_learner(builder.make_networks(*sizes), run_config.seed, demonstrations,
                                behaviour_clone=behaviour_clone)


def acting_learner(run_config: config_lib.ExperimentConfig, pose_data_dir: str | None = None):
    """(agent setup, environment factory, freshly initialised learner) of a run, built
    without demonstrations or cloning: restore parameters into it to act. ``pose_data_dir``:
    see ``agent_setup.make_agent``."""
    setup = agent_setup.make_agent(run_config, pose_data_dir)
    factory = environments.make_environment_factory(
        run_config.task, run_config.reward, run_config.horizon)
    return setup, factory, build_learner(run_config, setup, factory, behaviour_clone=False)


def latest_learner(workdir: str):
    """(run config, agent setup, environment factory, learner at its newest checkpoint).

    The learner is built without demonstrations: acting needs only its parameters.
    """
    run_config, _ = config_lib.load_config(workdir)
    setup, factory, learner = acting_learner(run_config)
    state = checkpointing.CheckpointManager(os.path.join(workdir, CHECKPOINT_DIR)).restore_latest(learner)
    if state is None:
        raise FileNotFoundError(f"{workdir!r} has no checkpoint yet")
    return run_config, setup, factory, learner


def run(run_config: config_lib.ExperimentConfig, workdir: str, overwrite: bool = False,
        log: Callable[[str], None] = print) -> dict:
    """Trains up to ``run_config.num_iterations``; returns the last iteration's row."""
    setup = agent_setup.make_agent(run_config)
    factory = environments.make_environment_factory(
        run_config.task, run_config.reward, run_config.horizon)
    prepare_workdir(workdir, run_config, overwrite)
    log(f"{run_config.run_name()}: {run_config.num_iterations} iterations x "
        f"{run_config.num_episodes} episodes x {run_config.horizon} steps in {workdir}")
    checkpoints = checkpointing.CheckpointManager(os.path.join(workdir, CHECKPOINT_DIR))
    latest = checkpoints.latest_state()
    if latest is not None and latest["iteration"] >= run_config.num_iterations:
        # Complete unless that checkpoint is damaged (restoring falls back past it).
        latest = checkpoints.restore_latest(build_learner(run_config, setup, factory))
        if latest["iteration"] >= run_config.num_iterations:
            log(f"{workdir} is complete: iteration {latest['iteration']} of {run_config.num_iterations}")
            return latest
    demonstrations = agent_setup.load_or_record_demonstrations(
        setup, factory, run_config, os.path.join(workdir, DEMONSTRATIONS_FILE))
    if demonstrations is not None:
        log(f"learning from {len(demonstrations.episode_lengths)} demonstrations "
            f"({len(demonstrations.actions)} steps)")
    # Cloning takes minutes and a checkpoint overwrites what it learns: clone only when
    # starting afresh, or when every checkpoint proves damaged.
    learner = build_learner(run_config, setup, factory, demonstrations, behaviour_clone=latest is None)
    state = checkpoints.restore_latest(learner)
    if state is None and latest is not None:
        learner = build_learner(run_config, setup, factory, demonstrations)
    if state is None:
        if demonstrations is not None and setup.npg_config.bc_epochs > 0:
            log(f"behaviour-cloned the policy ({setup.npg_config.bc_epochs} epochs)")
        state = {"iteration": 0, "total_steps": 0, "wall_seconds": 0.0, "eval_success_rate": None}
    start = state["iteration"]
    if start:
        log(f"resumed {workdir} from the checkpoint of iteration {start}")
    remaining = run_config.num_iterations - start
    loop = _TrainingLoop(run_config, setup, factory, workdir, learner, checkpoints, state, log)
    try:
        if demonstrations is not None and not start and run_config.eval_every:
            loop.evaluate_clone()
        npg.train(
            factory, setup.npg_config, num_iterations=remaining, seed=run_config.seed,
            backend=run_config.backend, num_workers=run_config.num_actors,
            conditioner_factory=setup.conditioner_factory, ray_address=run_config.ray_address,
            progress_fn=loop.after_iteration, learner=learner,
        )
    finally:
        loop.writer.close()
    return loop.last_row


def evaluate_workdir(workdir: str, episodes: int, seed: int = 0, video_episodes: int = 0) -> dict:
    """Evaluates the newest checkpoint in ``workdir``; writes and returns its summary.

    Writes ``EVAL_FILE``, ``EPISODES_FILE`` and, with ``video_episodes``, ``EVAL_VIDEO_FILE``.
    """
    check_evaluation_request(episodes, seed, video_episodes)
    if not os.path.exists(os.path.join(workdir, config_lib.CONFIG_FILE)):
        raise config_lib.UsageError(f"{workdir!r} holds no run (no {config_lib.CONFIG_FILE})")
    run_config, setup, factory, learner = latest_learner(workdir)
    (policy,) = learner.get_variables(["policy"])
    return evaluate_policy(run_config, setup, factory, policy, learner.version, workdir,
                           episodes, seed, video_episodes)


def check_evaluation_request(episodes: int, seed: int, video_episodes: int):
    """UsageError unless the episode count, held-out seed set and filmed episodes are valid."""
    if episodes < 1:
        raise config_lib.UsageError(f"--episodes must be at least 1, got {episodes}")
    if not 0 <= seed < TRAINING_EVALUATION_STREAM:
        raise config_lib.UsageError(f"--seed must lie in [0, 2**32 - 1), got {seed}")
    if video_episodes < 0:
        raise config_lib.UsageError(f"--video_episodes must not be negative, got {video_episodes}")


def held_out_seeds(run_config: config_lib.ExperimentConfig, episodes: int, stream: int = 0) -> list[int]:
    """Episode seeds of held-out set ``stream`` for ``run_config``'s run: none of its training episodes."""
    exclude = evaluation.training_seeds(run_config.seed, run_config.num_iterations,
                                        run_config.num_episodes)
    return evaluation.evaluation_seeds(run_config.seed, episodes, exclude, stream=stream)


def evaluate_policy(run_config: config_lib.ExperimentConfig, setup: agent_setup.AgentSetup,
                    factory, policy, iteration: int, output_dir: str, episodes: int,
                    seed: int = 0, video_episodes: int = 0) -> dict:
    """The deterministic ``policy`` on ``episodes`` held-out episodes of ``run_config``'s run.

    The episodes are the ones ``evaluate_workdir`` draws for that run (none of its training
    episodes); writes ``EVAL_FILE``, ``EPISODES_FILE`` and, with ``video_episodes``,
    ``EVAL_VIDEO_FILE`` into ``output_dir`` and returns the summary.
    """
    seeds = held_out_seeds(run_config, episodes, seed)
    evaluator = evaluation.PolicyEvaluator(factory, setup.conditioner_factory)
    results, clip = evaluator(policy, seeds, video_episodes=min(video_episodes, episodes))
    os.makedirs(output_dir, exist_ok=True)
    fields = [field.name for field in dataclasses.fields(evaluation.EpisodeResult)]
    with atomic.atomic_open(os.path.join(output_dir, EPISODES_FILE), "w", newline="") as f:
        writer = csv.DictWriter(f, fields)
        writer.writeheader()
        writer.writerows(dataclasses.asdict(result) for result in results)
    if clip is not None:
        clip.write(os.path.join(output_dir, EVAL_VIDEO_FILE))
    summary = dict(evaluation.summarize(results), iteration=iteration, seed=seed)
    config_lib.write_json_atomically(os.path.join(output_dir, EVAL_FILE), summary)
    return summary


class _TrainingLoop:
    """What happens after each learner update: metrics, evaluation, video, checkpoint."""

    def __init__(self, run_config, setup, factory, workdir, learner, checkpoints, state, log):
        self._config = run_config
        self._setup = setup
        self._factory = factory
        self._workdir = workdir
        self._learner = learner
        self._checkpoints = checkpoints
        self._state = dict(state)
        self._log = log
        self._start_iteration = state["iteration"]
        self._session_start = time.perf_counter()
        self._evaluation_seeds = None
        self._evaluator = None
        self.writer = metrics.MetricsWriter(workdir, resume_iteration=state["iteration"])
        self.last_row = dict(state)

    def _due(self, every: int, iteration: int) -> bool:
        return every > 0 and (iteration % every == 0 or iteration == self._config.num_iterations)

    def after_iteration(self, update_metrics: dict):
        c = self._config
        iteration = self._learner.version
        elapsed = update_metrics["sampling_seconds"] + update_metrics["update_seconds"]
        self._state["total_steps"] += update_metrics["num_steps"]
        row = dict(update_metrics, iteration=iteration, total_steps=self._state["total_steps"],
                   steps_per_second=update_metrics["num_steps"] / max(elapsed, 1e-9))
        evaluate, film = self._due(c.eval_every, iteration), self._due(c.video_every, iteration)
        if evaluate or film:
            row.update(self._evaluate(iteration, evaluate, film))
        session = time.perf_counter() - self._session_start
        row["wall_seconds"] = self._state["wall_seconds"] + session
        self.writer.write(row)
        if self._due(c.checkpoint_every, iteration):
            self._checkpoints.save(iteration, self._learner, {
                "total_steps": self._state["total_steps"], "wall_seconds": row["wall_seconds"],
                "eval_success_rate": self._state["eval_success_rate"]})
        per_iteration = session / (iteration - self._start_iteration)
        eta = per_iteration * (c.num_iterations - iteration)
        self._log(metrics.format_log_line(
            dict(row, eval_success_rate=self._state["eval_success_rate"]), c.num_iterations, eta))
        self.last_row = row

    def evaluate_clone(self):
        """Row 0 of the metrics: the behaviour-cloned policy's evaluation, before any update,
        so a run's success curve starts from the clone it improves on."""
        row = dict(iteration=0, total_steps=0, **self._evaluate(0, evaluate=True, film=False))
        row["wall_seconds"] = time.perf_counter() - self._session_start
        self.writer.write(row)
        self._log(f"behaviour clone: eval success {100 * row['eval_success_rate']:.1f}% "
                  f"return {row['eval_return_mean']:.2f} ({self._config.eval_episodes} episodes)")

    def _evaluate(self, iteration: int, evaluate: bool, film: bool) -> dict:
        c = self._config
        if self._evaluation_seeds is None:
            exclude = evaluation.training_seeds(c.seed, c.num_iterations, c.num_episodes)
            self._evaluation_seeds = evaluation.evaluation_seeds(
                c.seed, max(c.eval_episodes, 1), exclude, stream=TRAINING_EVALUATION_STREAM)
        seeds = self._evaluation_seeds if evaluate else self._evaluation_seeds[:1]
        if self._evaluator is None:
            self._evaluator = evaluation.PolicyEvaluator(self._factory, self._setup.conditioner_factory)
        (policy,) = self._learner.get_variables(["policy"])
        results, clip = self._evaluator(policy, seeds, video_episodes=1 if film else 0)
        if film:
            clip.write(os.path.join(self._workdir, VIDEO_DIR, f"iteration_{iteration:08d}.mp4"))
        if not evaluate:
            return {}
        summary = evaluation.summarize(results)
        self._state["eval_success_rate"] = summary["success_rate"]
        return {"eval_success_rate": summary["success_rate"], "eval_return_mean": summary["mean_return"]}
