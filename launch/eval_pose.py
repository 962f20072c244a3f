"""Evaluates a pose checkpoint against simple baselines on the held-out tuples.

    python -m launch.eval_pose --output_dir=/tmp/pose_eval [--json] [--squeeze=0.2]

Prints per-joint MSE and RMSE as % of joint range for the transformer, the mean reference
pose, nearest-neighbour retrieval by affordance and an MLP of similar parameter count
(trained here with the transformer's optimiser, criterion and seed), then each method's
hold rate per object: the pose commanded at the held-out grasp's placement (plus
``--squeeze`` of the power synergy's span, for every method alike) must keep the object in
the hand through the grasp library's lift and shake (ground truth beside them).
Writes ``pose_eval.json`` and a Figure-3-style ``pose_eval.png`` into ``--output_dir``
(``tdrl_suite.models.pose_evaluation``); with ``--json`` the last line printed is
``{"hold_rate": {method: {object: rate}}, "worst_joint_rmse_pct": {method: value},
"num_test_grasps": {object: n}}``.
"""

import json
from pathlib import Path

from absl import app, flags

from tdrl_suite.models import pose_dataset, pose_evaluation, train_pose

_CHECKPOINT = flags.DEFINE_string("checkpoint", None, "Checkpoint to evaluate (default: shipped).")
_TUPLES = flags.DEFINE_string(
    "tuples", "tdrl_suite.models.pose_dataset:load_tuples",
    "module:function returning (affordances, reference_poses, target_poses) for a split.")
_LIBRARY = flags.DEFINE_string("library", None,
                               "Grasp library of the default tuples and the hold test (default: shipped).")
_HOLD = flags.DEFINE_bool("hold", True, "Test whether each pose holds its object (default tuples only).")
_SQUEEZE = flags.DEFINE_float(
    "squeeze", 0.0, "Hold test: add this fraction of the power synergy's span to every commanded "
    "pose (0: the pose itself; the finger servos at the contact angles press little).")
_JSON = flags.DEFINE_bool("json", False, "Print the summary as one JSON object, last.")
_OUTPUT_DIR = flags.DEFINE_string("output_dir", "pose_eval", "Where the PNG and JSON go.")
_SEED = flags.DEFINE_integer("seed", 0, "Seeds the MLP baseline and its validation split.")
_VAL_FRACTION = flags.DEFINE_float("val_fraction", 0.05, "Training tuples held out for the MLP.")
_MLP_MAX_STEPS = flags.DEFINE_integer("mlp_max_steps", train_pose.TrainConfig.max_steps,
                                      "Step budget of the MLP baseline.")
_DEFAULT_TUPLES = "tdrl_suite.models.pose_dataset:load_tuples"


def main(argv):
    del argv
    if _TUPLES.value == _DEFAULT_TUPLES:
        libraries = pose_dataset.load_libraries(_LIBRARY.value)
        source = lambda split: pose_dataset.make_tuples(libraries, split)  # noqa: E731
    elif _HOLD.value:
        raise app.UsageError(f"the hold test replays the grasps of the library tuples "
                             f"({_DEFAULT_TUPLES}); with --tuples={_TUPLES.value} pass --nohold")
    elif _LIBRARY.value:
        raise app.UsageError("--library is read only with the default --tuples")
    else:
        source = train_pose.load_tuple_source(_TUPLES.value)
    c = pose_evaluation.compare(source, _CHECKPOINT.value, _SEED.value, _VAL_FRACTION.value,
                                _MLP_MAX_STEPS.value, libraries if _HOLD.value else None,
                                _SQUEEZE.value)
    print(f"{len(c.test_targets)} held-out tuples; transformer "
          f"{pose_evaluation.parameter_count(c.prior.variables)} parameters, MLP "
          f"{pose_evaluation.parameter_count(c.mlp_result.variables)} ({c.mlp_result.steps} steps, "
          f"{'converged' if c.mlp_result.converged else 'budget spent'})")
    if "val_max_range_error" in c.prior.metadata:
        print(f"transformer on its validation tuples (targets from the training grasps): worst "
              f"joint {100 * c.prior.metadata['val_max_range_error']:.2f}% of range")
    print(pose_evaluation.table(c.errors))
    if c.hold_rates is not None:
        summary = pose_evaluation.summary(c)
        print(f"\nholds through lift and shake, per object (test grasps "
              f"{summary['num_test_grasps']}; every test tuple's pose):")
        print(pose_evaluation.hold_table(c.hold_rates))
    pose_evaluation.write(c, Path(_OUTPUT_DIR.value))
    if _JSON.value:
        print(json.dumps(pose_evaluation.summary(c)))


if __name__ == "__main__":
    app.run(main)
