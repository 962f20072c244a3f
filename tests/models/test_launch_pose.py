"""The real launchers in subprocesses, on synthetic tuples with a tiny budget."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tdrl_suite.models import PosePrior
from tdrl_suite.tasks.joints import FINGER_JOINTS

REPO = Path(__file__).resolve().parents[2]
TUPLES = "pose_fixtures:load_tuples"


def _run(module, *args, returncode=0):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(Path(__file__).parent)]))
    completed = subprocess.run([sys.executable, "-m", module, *args], cwd=REPO, env=env,
                               capture_output=True, text=True, timeout=600)
    assert completed.returncode == returncode, completed.stderr[-3000:]
    return completed


def test_the_hold_test_refuses_tuples_that_are_not_the_library_s():
    refused = _run("launch.eval_pose", f"--tuples={TUPLES}", returncode=1)
    assert "pass --nohold" in refused.stderr


@pytest.mark.slow  # About 3 min: every held-out tuple's pose of five methods replayed in MuJoCo.
def test_eval_pose_reports_hold_rates_of_every_method_as_json(tmp_path):
    evaluated = _run("launch.eval_pose", "--mlp_max_steps=20", "--json",
                     f"--output_dir={tmp_path}")
    summary = json.loads(evaluated.stdout.strip().splitlines()[-1])
    methods = {"transformer", "ground_truth", "mean_reference", "nearest_neighbour", "mlp"}
    assert set(summary["hold_rate"]) == methods and set(summary["worst_joint_rmse_pct"]) == methods
    objects = {"apple", "banana", "light_bulb", "camera", "hammer", "bottle"}
    assert all(set(rates) == objects for rates in summary["hold_rate"].values())
    assert set(summary["num_test_grasps"]) == objects
    assert summary["worst_joint_rmse_pct"]["ground_truth"] == 0.0
    assert "holds through lift and shake" in evaluated.stdout
    report = json.loads((tmp_path / "pose_eval.json").read_text())
    assert report["hold_rate"] == summary["hold_rate"]


@pytest.mark.slow  # About 22 s: trains the pose transformer.
def test_train_then_eval(tmp_path):
    checkpoint = tmp_path / "pose.msgpack"
    trained = _run("launch.train_pose", f"--tuples={TUPLES}", f"--output={checkpoint}",
                   "--max_steps=20", "--num_heads=2", "--ff_dim=16", "--seed=1")
    assert "epoch 1 step" in trained.stderr and "step budget spent after 20 steps" in trained.stderr
    prior = PosePrior.load(checkpoint)
    assert prior.config.num_heads == 2 and prior.metadata["steps"] == 20
    assert prior.metadata["num_train_tuples"] + prior.metadata["num_val_tuples"] == 16_500
    assert "--max_steps=20" in prior.metadata["command"]

    output_dir = tmp_path / "eval"
    evaluated = _run("launch.eval_pose", f"--tuples={TUPLES}", f"--checkpoint={checkpoint}",
                     f"--output_dir={output_dir}", "--mlp_max_steps=20", "--nohold")
    assert "250 held-out tuples" in evaluated.stdout
    assert all(name in evaluated.stdout for name in FINGER_JOINTS)
    report = json.loads((output_dir / "pose_eval.json").read_text())
    assert set(report["methods"]) == {"transformer", "mean reference pose", "nearest neighbour", "MLP"}
    for errors in report["methods"].values():
        assert len(errors["mse"]) == 22 and np.all(np.isfinite(errors["mse"]))
    assert (output_dir / "pose_eval.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
