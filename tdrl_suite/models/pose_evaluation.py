"""The pose transformer against simple baselines on the held-out tuples (``launch.eval_pose``).

The baselines: the mean reference pose, nearest-neighbour retrieval by affordance and an
MLP of similar parameter count, trained with the transformer's optimiser, criterion and seed.
"""

import json
from pathlib import Path
from typing import NamedTuple

import jax
import numpy as np
from absl import logging
from matplotlib.figure import Figure

from tdrl_suite.models import pose_baselines, train_pose
from tdrl_suite.models.prior import PosePrior
from tdrl_suite.tasks.joints import FINGER_JOINT_RANGES, FINGER_JOINTS

FINGERS = {"index": "FF", "middle": "MF", "ring": "RF", "little": "LF", "thumb": "TH"}


def parameter_count(variables) -> int:
    return sum(int(np.size(leaf)) for leaf in jax.tree_util.tree_leaves(variables["params"]))


def table(errors: dict) -> str:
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


def figure(targets, predictions, errors: dict, path: Path) -> None:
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


class Comparison(NamedTuple):
    """What ``compare`` measured: per method (name -> array) predictions and per-joint errors."""

    prior: PosePrior
    test_targets: np.ndarray
    predictions: dict
    errors: dict
    mlp_result: train_pose.TrainResult


def compare(source, checkpoint: str | None, seed: int, val_fraction: float,
            mlp_max_steps: int) -> Comparison:
    """Evaluates the checkpoint (None: the shipped one) and the baselines on ``source``'s tuples."""
    train_tuples = train_pose.check_tuples(source("train"))
    test_affordances, test_references, test_targets = train_pose.check_tuples(source("test"))
    prior = PosePrior.load(checkpoint)

    fit_tuples, val_tuples = train_pose.split_validation(train_tuples, val_fraction, seed)
    mlp = pose_baselines.PoseMLP(pose_baselines.PoseMLPConfig())
    mlp_result = train_pose.train(
        mlp, fit_tuples, val_tuples, train_pose.TrainConfig(max_steps=mlp_max_steps, seed=seed))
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
    return Comparison(prior, test_targets, predictions, errors, mlp_result)


def write(comparison: Comparison, output_dir: Path):
    """Writes ``pose_eval.png`` (Figure 3 style) and ``pose_eval.json`` into ``output_dir``."""
    c = comparison
    output_dir.mkdir(parents=True, exist_ok=True)
    figure(c.test_targets, c.predictions["transformer"], c.errors, output_dir / "pose_eval.png")
    report = {
        "checkpoint": c.prior.metadata,
        "num_test_tuples": len(c.test_targets),
        "joint_names": list(FINGER_JOINTS),
        "mlp": {"steps": c.mlp_result.steps, "converged": c.mlp_result.converged,
                "parameters": parameter_count(c.mlp_result.variables)},
        "methods": {name: {key: value.tolist() for key, value in error.items()}
                    for name, error in c.errors.items()},
    }
    (output_dir / "pose_eval.json").write_text(json.dumps(report, indent=1))
    logging.info("wrote %s and %s", output_dir / "pose_eval.png", output_dir / "pose_eval.json")
