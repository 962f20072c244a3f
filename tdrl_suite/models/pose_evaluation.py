"""The pose transformer against simple baselines on the held-out tuples (``launch.eval_pose``).

The baselines: the mean reference pose, nearest-neighbour retrieval by affordance and an
MLP of similar parameter count, trained with the transformer's optimiser, criterion and seed.

Two criteria: each joint's error against the held-out grasp's pose (the paper's), and
whether the pose holds the object (``hold_rates``): the hand is placed at the held-out
grasp's placement, the fingers close to the predicted pose, and the object must stay in
the hand through the grasp library's lift-and-shake test. Ground truth, the held-out
grasp's own finger angles commanded the same way, bounds what a pose can do there.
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
GROUND_TRUTH = "ground truth"
# The names `launch.eval_pose --json` reports each method under.
JSON_NAMES = {"transformer": "transformer", GROUND_TRUTH: "ground_truth",
              "mean reference pose": "mean_reference", "nearest neighbour": "nearest_neighbour",
              "MLP": "mlp"}
COLOURS = {"transformer": "tab:blue", "mean reference pose": "tab:orange",
           "nearest neighbour": "tab:green", "MLP": "tab:red", GROUND_TRUTH: "tab:gray"}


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


def hold_rates(predictions: dict, targets: list, libraries: dict, seed: int = 0,
               squeeze: float = 0.0) -> dict:
    """{method: {object: fraction of its test tuples whose pose holds}}, ground truth first.

    ``predictions`` maps a method to (n, 22) poses for the n test tuples whose targets are
    ``targets`` ((object, library grasp index), ``pose_dataset.target_grasps``). Each pose
    is commanded to the fingers at the target grasp's placement and object pose and must
    survive ``grasps.replay_grasp``'s lift and shake. With ``squeeze`` > 0 the command is
    the pose plus that fraction of the power synergy's span (pre-shape to power grasp),
    within the joint limits, for every method alike: the finger servos commanded to the
    contact angles themselves press little on the object. Replays are deterministic, so a
    pose repeated for the same grasp is replayed once.
    """
    from tdrl_suite import tasks
    from tdrl_suite.expert import grasps
    from tdrl_suite.expert.placement import POWER_GRASP, PRESHAPE

    if not squeeze >= 0.0:
        raise ValueError(f"squeeze must be >= 0, got {squeeze}")

    if any(len(poses) != len(targets) for poses in predictions.values()):
        raise ValueError(f"every method needs one pose per test tuple ({len(targets)})")
    environments, replays = {}, {}

    def holds(name, index, pose):
        key = (name, index, np.asarray(pose, np.float32).tobytes())
        if key not in replays:
            if name not in environments:
                environments[name] = tasks.load(f"relocate_{name}", seed=seed)
            command = np.clip(np.asarray(pose, np.float64) + squeeze * (POWER_GRASP - PRESHAPE),
                              FINGER_JOINT_RANGES[:, 0], FINGER_JOINT_RANGES[:, 1])
            grasp = dict(libraries[name].grasp(index), finger_commands=command)
            replays[key] = grasps.replay_grasp(environments[name], grasp)
        return replays[key]

    truth = np.array([libraries[name].finger_poses[index] for name, index in targets])
    methods = {GROUND_TRUTH: truth, **predictions}
    rates = {}
    for method, poses in methods.items():
        held = {}
        for (name, index), pose in zip(targets, poses):
            held.setdefault(name, []).append(holds(name, index, pose))
        rates[method] = {name: float(np.mean(values)) for name, values in held.items()}
    return rates


def hold_table(rates: dict) -> str:
    """Hold rate (%) per object (rows) and method (columns)."""
    names = list(rates)
    objects = list(next(iter(rates.values())))
    lines = ["object     " + "".join(f"| {n:>20} " for n in names)]
    for name in objects:
        lines.append(f"{name:10} " + "".join(f"| {100 * rates[m][name]:19.1f}% " for m in names))
    lines.append(f"{'mean':10} " + "".join(
        f"| {100 * np.mean(list(rates[m].values())):19.1f}% " for m in names))
    return "\n".join(lines)


def summary(comparison: "Comparison") -> dict:
    """What ``launch.eval_pose --json`` prints: hold rates, worst-joint RMSE % and test grasps."""
    c = comparison
    worst = {JSON_NAMES[name]: 100 * float(np.max(e["range_error"])) for name, e in c.errors.items()}
    worst["ground_truth"] = 0.0
    grasps_per_object = {}
    for name, index in c.test_grasps or ():  # None: compared without the hold test.
        grasps_per_object.setdefault(name, set()).add(index)
    return {"hold_rate": {JSON_NAMES[m]: rates for m, rates in (c.hold_rates or {}).items()},
            "worst_joint_rmse_pct": worst,
            "num_test_grasps": {name: len(ids) for name, ids in grasps_per_object.items()}}


def figure(targets, predictions, errors: dict, path: Path, rates: dict | None = None) -> None:
    """Per-finger GT vs predicted joint-angle distributions (top), per-joint MSE (middle) and,
    with ``rates``, each method's hold rate per object (bottom)."""
    rows = 2 if rates is None else 3
    figure = Figure(figsize=(18, 8 if rates is None else 11), layout="constrained")
    grid = figure.add_gridspec(rows, len(FINGERS), height_ratios=(1.3, 1, 1)[:rows])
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
                 error["mse"], width, label=name, color=COLOURS.get(name))
    spans = FINGER_JOINT_RANGES[:, 1] - FINGER_JOINT_RANGES[:, 0]
    axis.scatter(np.arange(len(FINGER_JOINTS)), (0.05 * spans) ** 2, marker="_", s=400,
                 color="black", label="criterion: RMSE = 5% of range")
    axis.set_xticks(np.arange(len(FINGER_JOINTS)), FINGER_JOINTS)
    axis.set_yscale("log")
    axis.set_ylabel("MSE (rad²) on held-out tuples")
    axis.legend(ncol=len(errors) + 1, fontsize=8)
    if rates is not None:
        axis = figure.add_subplot(grid[2, :])
        objects = list(next(iter(rates.values())))
        width = 0.8 / len(rates)
        for i, (name, per_object) in enumerate(rates.items()):
            axis.bar(np.arange(len(objects)) + (i - (len(rates) - 1) / 2) * width,
                     [100 * per_object[o] for o in objects], width, label=name,
                     color=COLOURS.get(name))
        axis.set_xticks(np.arange(len(objects)), objects)
        axis.set_ylim(0, 125)
        axis.set_yticks(range(0, 101, 20))
        axis.set_ylabel("holds through lift and shake (%)")
        axis.legend(ncol=len(rates), fontsize=8, loc="upper center")
    figure.savefig(path, dpi=110)


class Comparison(NamedTuple):
    """What ``compare`` measured: per method (name -> array) predictions and per-joint errors."""

    prior: PosePrior
    test_targets: np.ndarray
    predictions: dict
    errors: dict
    mlp_result: train_pose.TrainResult
    test_grasps: list | None = None
    hold_rates: dict | None = None


def compare(source, checkpoint: str | None, seed: int, val_fraction: float,
            mlp_max_steps: int, libraries: dict | None = None, squeeze: float = 0.0) -> Comparison:
    """Evaluates the checkpoint (None: the shipped one) and the baselines on ``source``'s tuples.

    With ``libraries`` (the grasp libraries ``source``'s tuples were made from, by
    ``pose_dataset.make_tuples``) each pose is also tested for whether it holds its object
    (``hold_rates``, with ``squeeze``).
    """
    train_tuples = train_pose.check_tuples(source("train"))
    test_affordances, test_references, test_targets = train_pose.check_tuples(source("test"))
    prior = PosePrior.load(checkpoint)

    fit_tuples, val_tuples = train_pose.split_validation(train_tuples, val_fraction, seed)
    # The baselines read the affordances as the checkpoint's transformer does.
    yaw_encoding = prior.config.yaw_encoding
    mlp = pose_baselines.PoseMLP(pose_baselines.PoseMLPConfig(yaw_encoding=yaw_encoding))
    mlp_result = train_pose.train(
        mlp, fit_tuples, val_tuples, train_pose.TrainConfig(max_steps=mlp_max_steps, seed=seed))
    logging.info("MLP baseline: %d steps, converged %s, %.0f s",
                 mlp_result.steps, mlp_result.converged, mlp_result.seconds)

    predictions = {
        "transformer": prior(test_affordances, test_references),
        "mean reference pose": pose_baselines.mean_reference_pose(test_affordances, test_references),
        "nearest neighbour": pose_baselines.NearestNeighbour(train_tuples[0], train_tuples[2], yaw_encoding)(
            test_affordances, test_references),
        "MLP": train_pose.predict(jax.jit(mlp.apply), mlp_result.variables,
                                  test_affordances, test_references),
    }
    errors = {}
    for name, predicted in predictions.items():
        mse, range_error = train_pose.joint_errors(predicted, test_targets)
        errors[name] = {"mse": mse, "range_error": range_error}
    if libraries is None:
        return Comparison(prior, test_targets, predictions, errors, mlp_result)
    from tdrl_suite.models import pose_dataset

    test_grasps = pose_dataset.target_grasps(libraries, "test")
    expected = pose_dataset.make_tuples(libraries, "test")[2]
    if len(test_grasps) != len(test_targets) or not np.allclose(expected, test_targets):
        raise ValueError("the test tuples were not made from these grasp libraries")
    rates = hold_rates(predictions, test_grasps, libraries, seed, squeeze)
    return Comparison(prior, test_targets, predictions, errors, mlp_result, test_grasps, rates)


def write(comparison: Comparison, output_dir: Path):
    """Writes ``pose_eval.png`` (Figure 3 style) and ``pose_eval.json`` into ``output_dir``."""
    c = comparison
    output_dir.mkdir(parents=True, exist_ok=True)
    figure(c.test_targets, c.predictions["transformer"], c.errors, output_dir / "pose_eval.png",
           c.hold_rates)
    report = {
        "checkpoint": c.prior.metadata,
        "num_test_tuples": len(c.test_targets),
        "joint_names": list(FINGER_JOINTS),
        "mlp": {"steps": c.mlp_result.steps, "converged": c.mlp_result.converged,
                "parameters": parameter_count(c.mlp_result.variables)},
        "methods": {name: {key: value.tolist() for key, value in error.items()}
                    for name, error in c.errors.items()},
        **summary(c),
    }
    (output_dir / "pose_eval.json").write_text(json.dumps(report, indent=1))
    logging.info("wrote %s and %s", output_dir / "pose_eval.png", output_dir / "pose_eval.json")
