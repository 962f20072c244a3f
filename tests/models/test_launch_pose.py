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


def _run(module, *args):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(Path(__file__).parent)]))
    completed = subprocess.run([sys.executable, "-m", module, *args], cwd=REPO, env=env,
                               capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr[-3000:]
    return completed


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
                     f"--output_dir={output_dir}", "--mlp_max_steps=20")
    assert "250 held-out tuples" in evaluated.stdout
    assert all(name in evaluated.stdout for name in FINGER_JOINTS)
    report = json.loads((output_dir / "pose_eval.json").read_text())
    assert set(report["methods"]) == {"transformer", "mean reference pose", "nearest neighbour", "MLP"}
    for errors in report["methods"].values():
        assert len(errors["mse"]) == 22 and np.all(np.isfinite(errors["mse"]))
    assert (output_dir / "pose_eval.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
