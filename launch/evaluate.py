"""Evaluates a run's newest checkpoint, or a shipped policy: success over held-out episodes.

    python -m launch.evaluate --workdir=runs/relocate_bottle_npg_0 --episodes=100 [--seed=1] [--video]
    python -m launch.evaluate --shipped=relocate_camera [--output_dir=runs/shipped/relocate_camera] --video

The deterministic policy (its mean action) runs on ``--episodes`` seeds that no
training iteration of the run used (the paper's protocol). Writes ``eval.json`` and
``eval_episodes.csv`` (and ``eval.mp4`` with ``--video``) in the workdir, or for a
shipped policy (``tdrl_suite/data/policies``, written by ``launch.ship``) in
``--output_dir``, and prints eval.json as its last line
(``tdrl_suite.experiments.run_experiment.evaluate_workdir``, ``shipped.evaluate_shipped``).
"""

import json
import sys

from absl import app, flags

from launch import console
from tdrl_suite.experiments import checkpointing, config as config_lib, run_experiment, shipped

_WORKDIR = flags.DEFINE_string("workdir", None, "A run directory written by launch.run.")
_SHIPPED = flags.DEFINE_string(
    "shipped", None, "Instead of --workdir: the task of a policy shipped with the package "
    f"(the package ships: {', '.join(shipped.shipped_tasks()) or 'none'}).")
_OUTPUT_DIR = flags.DEFINE_string(
    "output_dir", None, "Where --shipped writes its evaluation (default runs/shipped/<task>).")
_EPISODES = flags.DEFINE_integer("episodes", 100, "Evaluation episodes (the paper: 100).")
_SEED = flags.DEFINE_integer("seed", 0, "Which held-out seed set to draw (0, 1, ...).")
_POLICIES_DIR = flags.DEFINE_string(
    "policies_dir", shipped.POLICIES_DIR, "Where --shipped looks for shipped policies.")
_VIDEO = flags.DEFINE_boolean(
    "video", False, f"Also write {run_experiment.EVAL_VIDEO_FILE} of the first episodes.")
_VIDEO_EPISODES = flags.DEFINE_integer("video_episodes", 1, "Episodes filmed with --video.")


def main(argv):
    console.quiet_unless_verbose()
    if len(argv) > 1:
        sys.exit(f"launch.evaluate: error: unexpected arguments {argv[1:]}")
    try:
        video_episodes = _VIDEO_EPISODES.value if _VIDEO.value else 0
        if (_WORKDIR.value is None) == (_SHIPPED.value is None):
            raise config_lib.UsageError("give exactly one of --workdir and --shipped")
        if _SHIPPED.value is not None:
            output_dir = _OUTPUT_DIR.value or f"runs/shipped/{_SHIPPED.value}"
            summary = shipped.evaluate_shipped(_SHIPPED.value, output_dir, _EPISODES.value,
                                               _SEED.value, video_episodes, _POLICIES_DIR.value)
        elif _OUTPUT_DIR.value is not None:
            raise config_lib.UsageError("--output_dir goes with --shipped; "
                                        "a workdir's evaluation is written into the workdir")
        else:
            summary = run_experiment.evaluate_workdir(_WORKDIR.value, _EPISODES.value, _SEED.value,
                                                      video_episodes)
    except (config_lib.UsageError, FileNotFoundError, checkpointing.CheckpointError,
            shipped.ShippedPolicyError) as error:
        print(f"launch.evaluate: error: {error}", file=sys.stderr)
        sys.exit(2)
    print(json.dumps(summary, sort_keys=True), flush=True)


if __name__ == "__main__":
    app.run(main)
