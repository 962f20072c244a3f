"""Evaluates a pose checkpoint against simple baselines on the held-out tuples.

    python -m launch.eval_pose --output_dir=/tmp/pose_eval

Prints per-joint MSE and RMSE as % of joint range for the transformer, the mean reference
pose, nearest-neighbour retrieval by affordance and an MLP of similar parameter count
(trained here with the transformer's optimiser, criterion and seed), and writes
``pose_eval.json`` and a Figure-3-style ``pose_eval.png`` into ``--output_dir``.
"""

import json
from pathlib import Path

import jax
import numpy as np
from absl import app, flags, logging
from matplotlib.figure import Figure

from tdrl_suite.models import pose_baselines, train_pose
from tdrl_suite.models.prior import PosePrior
from tdrl_suite.tasks.joints import FINGER_JOINT_RANGES, FINGER_JOINTS

_CHECKPOINT = flags.DEFINE_string("checkpoint", None, "Checkpoint to evaluate (default: shipped).")
_TUPLES = flags.DEFINE_string(
    "tuples", "tdrl_suite.models.pose_dataset:load_tuples",
    "module:function returning (affordances, reference_poses, target_poses) for a split.")
_OUTPUT_DIR = flags.DEFINE_string("output_dir", "pose_eval", "Where the PNG and JSON go.")
_SEED = flags.DEFINE_integer("seed", 0, "Seeds the MLP baseline and its validation split.")
_VAL_FRACTION = flags.DEFINE_float("val_fraction", 0.05, "Training tuples held out for the MLP.")
_MLP_MAX_STEPS = flags.DEFINE_integer("mlp_max_steps", train_pose.TrainConfig.max_steps,
                                      "Step budget of the MLP baseline.")

FINGERS = {"index": "FF", "middle": "MF", "ring": "RF", "little": "LF", "thumb": "TH"}


def _parameter_count(variables) -> int:
    return sum(int(np.size(leaf)) for leaf in jax.tree_util.tree_leaves(variables["params"]))


def _table(errors: dict) -> str:
    """Per-joint MSE and RMSE % of range, one column pair per method, plus summary rows."""
    names = list(errors)
    lines = ["joint  range  " + "".join(f"| {n:>24} " for n in names),
             "              " + "| {:>11} {:>12} ".format("MSE rad²", "RMSE %range") * len(names)]
    for j, joint in enumerate(FINGER_JOINTS):
        span = FINGER_JOINT_RANGES[j, 1] - FINGER_JOINT_RANGES[j, 0]
        lines.append(f"{joint:5}  {span:5.3f}  " + "".join(
            f"| {e['mse'][j]:11.2e} {100 * e['range_error'][j]:12.2f} " for e in errors.values()))
    summary = [("max", np.max), ("mean", np.mean)]
    for label, reduce in summary:
        lines.append(f"{label:13} " + "".join(
            f"| {reduce(e['mse']):11.2e} {100 * reduce(e['range_error']):12.2f} "
            for e in errors.values()))
    lines.append("joints < 5%   " + "".join(
        f"| {int(np.sum(e['range_error'] < 0.05)):>21}/22 " for e in errors.values()))
    return "\n".join(lines)


def _figure(targets, predictions, errors: dict, path: Path) -> None:
    """Per-finger GT vs predicted joint-angle distributions (top), per-joint MSE (bottom)."""
    figure = Figure(figsize=(18, 8), layout="constrained")
    grid = figure.add_gridspec(2, len(FINGERS), height_ratios=(1.3, 1))
    for column, (finger, prefix) in enumerate(FINGERS.items()):
        axis = figure.add_subplot(grid[0, column])
        joints = [j for j, name in enumerate(FINGER_JOINTS) if name.startswith(prefix)]
        positions = np.arange(len(joints))
        for offset, data, colour, label in ((-0.2, targets, "tab:gray", "ground truth"),
                                            (0.2, predictions, "tab:blue", "transformer")):
            parts = axis.violinplot([data[:, j] for j in joints], positions + offset, widths=0.35,
                                    showmedians=True)
            for body in parts["bodies"]:
                body.set_facecolor(colour)
            for lines in ("cbars", "cmins", "cmaxes", "cmedians"):
                parts[lines].set_color(colour)
            axis.plot([], [], color=colour, label=label, linewidth=6)
        axis.set_xticks(positions, [FINGER_JOINTS[j] for j in joints])
        axis.set_title(finger)
        axis.set_ylabel("joint angle (rad)" if column == 0 else "")
        if column == 0:
            axis.legend(loc="best", fontsize=8)
    axis = figure.add_subplot(grid[1, :])
    width = 0.8 / len(errors)
    for i, (name, error) in enumerate(errors.items()):
        axis.bar(np.arange(len(FINGER_JOINTS)) + (i - (len(errors) - 1) / 2) * width,
                 error["mse"], width, label=name)
    spans = FINGER_JOINT_RANGES[:, 1] - FINGER_JOINT_RANGES[:, 0]
    axis.scatter(np.arange(len(FINGER_JOINTS)), (0.05 * spans) ** 2, marker="_", s=400,
                 color="black", label="criterion: RMSE = 5% of range")
    axis.set_xticks(np.arange(len(FINGER_JOINTS)), FINGER_JOINTS)
    axis.set_yscale("log")
    axis.set_ylabel("MSE (rad²) on held-out tuples")
    axis.legend(ncol=len(errors) + 1, fontsize=8)
    figure.savefig(path, dpi=110)


def main(argv):
    del argv
    source = train_pose.load_tuple_source(_TUPLES.value)
    train_tuples = train_pose.check_tuples(source("train"))
    test_affordances, test_references, test_targets = train_pose.check_tuples(source("test"))
    prior = PosePrior.load(_CHECKPOINT.value)

    fit_tuples, val_tuples = train_pose.split_validation(train_tuples, _VAL_FRACTION.value, _SEED.value)
    mlp = pose_baselines.PoseMLP(pose_baselines.PoseMLPConfig())
    mlp_result = train_pose.train(
        mlp, fit_tuples, val_tuples,
        train_pose.TrainConfig(max_steps=_MLP_MAX_STEPS.value, seed=_SEED.value))
    logging.info("MLP baseline: %d steps, converged %s, %.0f s",
                 mlp_result.steps, mlp_result.converged, mlp_result.seconds)

    predictions = {
        "transformer": prior(test_affordances, test_references),
        "mean reference pose": pose_baselines.mean_reference_pose(test_affordances, test_references),
        "nearest neighbour": pose_baselines.NearestNeighbour(train_tuples[0], train_tuples[2])(
            test_affordances, test_references),
        "MLP": train_pose.predict(jax.jit(mlp.apply), mlp_result.variables,
                                  test_affordances, test_references),
    }
    errors = {}
    for name, predicted in predictions.items():
        mse, range_error = train_pose.joint_errors(predicted, test_targets)
        errors[name] = {"mse": mse, "range_error": range_error}

    print(f"{len(test_targets)} held-out tuples; transformer "
          f"{_parameter_count(prior.variables)} parameters, MLP "
          f"{_parameter_count(mlp_result.variables)} ({mlp_result.steps} steps, "
          f"{'converged' if mlp_result.converged else 'budget spent'})")
    if "val_max_range_error" in prior.metadata:
        print(f"transformer on its validation tuples (targets from the training grasps): worst "
              f"joint {100 * prior.metadata['val_max_range_error']:.2f}% of range")
    print(_table(errors))

    output_dir = Path(_OUTPUT_DIR.value)
    output_dir.mkdir(parents=True, exist_ok=True)
    _figure(test_targets, predictions["transformer"], errors, output_dir / "pose_eval.png")
    report = {
        "checkpoint": prior.metadata,
        "num_test_tuples": len(test_targets),
        "joint_names": list(FINGER_JOINTS),
        "mlp": {"steps": mlp_result.steps, "converged": mlp_result.converged,
                "parameters": _parameter_count(mlp_result.variables)},
        "methods": {name: {key: value.tolist() for key, value in error.items()}
                    for name, error in errors.items()},
    }
    (output_dir / "pose_eval.json").write_text(json.dumps(report, indent=1))
    logging.info("wrote %s and %s", output_dir / "pose_eval.png", output_dir / "pose_eval.json")


if __name__ == "__main__":
    app.run(main)
