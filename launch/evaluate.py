"""Evaluates a run's newest checkpoint: success over held-out episodes (the paper's protocol).

    python -m launch.evaluate --workdir=runs/relocate_bottle_npg_0 --episodes=100 [--seed=1] [--video]

The deterministic policy (its mean action) runs on ``--episodes`` seeds that no
training iteration of the run used. Writes ``eval.json`` and ``eval_episodes.csv``
(and ``eval.mp4`` with ``--video``) in the workdir, and prints eval.json as its last line.
"""

import csv
import dataclasses
import json
import os
import sys

from absl import app, flags

from launch import config as config_lib
from launch import checkpointing, console, evaluation, experiment

EVAL_FILE = "eval.json"
EPISODES_FILE = "eval_episodes.csv"
VIDEO_FILE = "eval.mp4"

_WORKDIR = flags.DEFINE_string("workdir", None, "A run directory written by launch.run.")
_EPISODES = flags.DEFINE_integer("episodes", 100, "Evaluation episodes (the paper: 100).")
_SEED = flags.DEFINE_integer("seed", 0, "Which held-out seed set to draw (0, 1, ...).")
_VIDEO = flags.DEFINE_boolean("video", False, f"Also write {VIDEO_FILE} of the first episodes.")
_VIDEO_EPISODES = flags.DEFINE_integer("video_episodes", 1, "Episodes filmed with --video.")


def evaluate_workdir(workdir: str, episodes: int, seed: int = 0, video_episodes: int = 0) -> dict:
    """Evaluates the newest checkpoint in ``workdir``; writes and returns its summary."""
    if episodes < 1:
        raise config_lib.UsageError(f"--episodes must be at least 1, got {episodes}")
    if not 0 <= seed < experiment.TRAINING_EVALUATION_STREAM:
        raise config_lib.UsageError(f"--seed must lie in [0, 2**32 - 1), got {seed}")
    if video_episodes < 0:
        raise config_lib.UsageError(f"--video_episodes must not be negative, got {video_episodes}")
    if not os.path.exists(os.path.join(workdir, config_lib.CONFIG_FILE)):
        raise config_lib.UsageError(f"{workdir!r} holds no run (no {config_lib.CONFIG_FILE})")
    run_config, setup, factory, learner = experiment.latest_learner(workdir)
    exclude = evaluation.training_seeds(run_config.seed, run_config.num_iterations,
                                        run_config.num_episodes)
    seeds = evaluation.evaluation_seeds(run_config.seed, episodes, exclude, stream=seed)
    (policy,) = learner.get_variables(["policy"])
    evaluator = evaluation.PolicyEvaluator(factory, setup.conditioner_factory)
    results, clip = evaluator(policy, seeds, video_episodes=min(video_episodes, episodes))
    with open(os.path.join(workdir, EPISODES_FILE), "w", newline="") as f:
        fields = [field.name for field in dataclasses.fields(evaluation.EpisodeResult)]
        writer = csv.DictWriter(f, fields)
        writer.writeheader()
        writer.writerows(dataclasses.asdict(result) for result in results)
    if clip is not None:
        clip.write(os.path.join(workdir, VIDEO_FILE))
    summary = dict(evaluation.summarize(results), iteration=learner.version, seed=seed)
    config_lib.write_json_atomically(os.path.join(workdir, EVAL_FILE), summary)
    return summary


def main(argv):
    console.quiet_unless_verbose()
    if len(argv) > 1:
        sys.exit(f"launch.evaluate: error: unexpected arguments {argv[1:]}")
    try:
        if _WORKDIR.value is None:
            raise config_lib.UsageError("--workdir is required")
        summary = evaluate_workdir(_WORKDIR.value, _EPISODES.value, _SEED.value,
                                   _VIDEO_EPISODES.value if _VIDEO.value else 0)
    except (config_lib.UsageError, FileNotFoundError, checkpointing.CheckpointError) as error:
        print(f"launch.evaluate: error: {error}", file=sys.stderr)
        sys.exit(2)
    print(json.dumps(summary, sort_keys=True), flush=True)


if __name__ == "__main__":
    app.run(main)
