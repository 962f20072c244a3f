"""Evaluates a pose checkpoint against simple baselines on the held-out tuples.

    python -m launch.eval_pose --output_dir=/tmp/pose_eval

Prints per-joint MSE and RMSE as % of joint range for the transformer, the mean reference
pose, nearest-neighbour retrieval by affordance and an MLP of similar parameter count
(trained here with the transformer's optimiser, criterion and seed), and writes
``pose_eval.json`` and a Figure-3-style ``pose_eval.png`` into ``--output_dir``
(``tdrl_suite.models.pose_evaluation``).
"""

from pathlib import Path

from absl import app, flags

from tdrl_suite.models import pose_evaluation, train_pose

_CHECKPOINT = flags.DEFINE_string("checkpoint", None, "Checkpoint to evaluate (default: shipped).")
_TUPLES = flags.DEFINE_string(
    "tuples", "tdrl_suite.models.pose_dataset:load_tuples",
    "module:function returning (affordances, reference_poses, target_poses) for a split.")
_OUTPUT_DIR = flags.DEFINE_string("output_dir", "pose_eval", "Where the PNG and JSON go.")
_SEED = flags.DEFINE_integer("seed", 0, "Seeds the MLP baseline and its validation split.")
_VAL_FRACTION = flags.DEFINE_float("val_fraction", 0.05, "Training tuples held out for the MLP.")
_MLP_MAX_STEPS = flags.DEFINE_integer("mlp_max_steps", train_pose.TrainConfig.max_steps,
                                      "Step budget of the MLP baseline.")


def main(argv):
    del argv
    c = pose_evaluation.compare(train_pose.load_tuple_source(_TUPLES.value), _CHECKPOINT.value,
                                _SEED.value, _VAL_FRACTION.value, _MLP_MAX_STEPS.value)
    print(f"{len(c.test_targets)} held-out tuples; transformer "
          f"{pose_evaluation.parameter_count(c.prior.variables)} parameters, MLP "
          f"{pose_evaluation.parameter_count(c.mlp_result.variables)} ({c.mlp_result.steps} steps, "
          f"{'converged' if c.mlp_result.converged else 'budget spent'})")
    if "val_max_range_error" in c.prior.metadata:
        print(f"transformer on its validation tuples (targets from the training grasps): worst "
              f"joint {100 * c.prior.metadata['val_max_range_error']:.2f}% of range")
    print(pose_evaluation.table(c.errors))
    pose_evaluation.write(c, Path(_OUTPUT_DIR.value))


if __name__ == "__main__":
    app.run(main)
