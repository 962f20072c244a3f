"""Evaluates a run's newest checkpoint: success over held-out episodes (the paper's protocol).

    python -m launch.evaluate --workdir=runs/relocate_bottle_npg_0 --episodes=100 [--seed=1] [--video]

The deterministic policy (its mean action) runs on ``--episodes`` seeds that no
training iteration of the run used. Writes ``eval.json`` and ``eval_episodes.csv``
(and ``eval.mp4`` with ``--video``) in the workdir, and prints eval.json as its last line
(``tdrl_suite.experiments.run_experiment.evaluate_workdir``).
"""

import json
import sys

from absl import app, flags

from launch import console
from tdrl_suite.experiments import checkpointing, config as config_lib, run_experiment

_WORKDIR = flags.DEFINE_string("workdir", None, "A run directory written by launch.run.")
_EPISODES = flags.DEFINE_integer("episodes", 100, "Evaluation episodes (the paper: 100).")
_SEED = flags.DEFINE_integer("seed", 0, "Which held-out seed set to draw (0, 1, ...).")
_VIDEO = flags.DEFINE_boolean(
    "video", False, f"Also write {run_experiment.EVAL_VIDEO_FILE} of the first episodes.")
_VIDEO_EPISODES = flags.DEFINE_integer("video_episodes", 1, "Episodes filmed with --video.")


def main(argv):
    console.quiet_unless_verbose()
    if len(argv) > 1:
        sys.exit(f"launch.evaluate: error: unexpected arguments {argv[1:]}")
    try:
        if _WORKDIR.value is None:
            raise config_lib.UsageError("--workdir is required")
        summary = run_experiment.evaluate_workdir(_WORKDIR.value, _EPISODES.value, _SEED.value,
                                                  _VIDEO_EPISODES.value if _VIDEO.value else 0)
    except (config_lib.UsageError, FileNotFoundError, checkpointing.CheckpointError) as error:
        print(f"launch.evaluate: error: {error}", file=sys.stderr)
        sys.exit(2)
    print(json.dumps(summary, sort_keys=True), flush=True)


if __name__ == "__main__":
    app.run(main)
