"""launch.evaluate on a real run: eval.json as the last line, held-out seeds, per-episode CSV, MP4."""

import pytest
import csv
import json
import os
import shutil

import imageio.v3 as iio

from tdrl_suite.experiments import evaluation
from tests.launch.conftest import TINY_OVERRIDES, launch


def test_evaluate_prints_eval_json_last_and_uses_held_out_seeds(tiny_run):
    workdir, _ = tiny_run
    result = launch("evaluate", f"--workdir={workdir}", "--video")  # The paper's 100 trials.
    assert result.returncode == 0, result.stderr[-3000:]
    printed = json.loads(result.stdout.strip().splitlines()[-1])
    assert set(printed) >= {"success_rate", "mean_return", "episodes"}
    assert printed["episodes"] == 100 and printed["iteration"] == 2
    assert printed["success_rate"] == 0.0  # Two updates of 4 episodes cannot relocate anything.
    with open(os.path.join(workdir, "eval.json")) as f:
        assert json.load(f) == printed

    with open(os.path.join(workdir, "eval_episodes.csv")) as f:
        episodes = list(csv.DictReader(f))
    assert len(episodes) == 100
    assert all(int(e["length"]) == TINY_OVERRIDES["horizon"] for e in episodes)
    mean_return = sum(float(e["episode_return"]) for e in episodes) / len(episodes)
    assert abs(mean_return - printed["mean_return"]) < 1e-9
    lifted = sum(e["lifted"] == "True" for e in episodes) / len(episodes)
    assert printed["lifted_rate"] == lifted
    seeds = {int(e["seed"]) for e in episodes}
    training = evaluation.training_seeds(0, TINY_OVERRIDES["num_iterations"], TINY_OVERRIDES["num_episodes"])
    assert len(seeds) == 100 and not seeds & training

    frames = iio.imread(os.path.join(workdir, "eval.mp4"))
    assert frames.shape == (1 + TINY_OVERRIDES["horizon"] // 4, 240, 320, 3)


def test_evaluate_rejects_a_directory_without_a_run(tmp_path):
    result = launch("evaluate", f"--workdir={tmp_path}", "--episodes=3")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1].startswith("launch.evaluate: error: ")
    assert "holds no run" in result.stderr


@pytest.mark.slow  # About 15 s.
def test_evaluate_falls_back_past_a_truncated_newest_checkpoint_and_fails_cleanly_without_one(
        tiny_run, tmp_path):
    workdir = str(tmp_path / "run")
    shutil.copytree(tiny_run[0], workdir)
    checkpoints = os.path.join(workdir, "checkpoints")
    newest = os.path.join(checkpoints, "ckpt_00000002", "learner.msgpack")
    with open(newest, "r+b") as f:
        f.truncate(os.path.getsize(newest) // 3)
    result = launch("evaluate", f"--workdir={workdir}", "--episodes=2")
    assert result.returncode == 0, result.stderr[-3000:]
    assert json.loads(result.stdout.strip().splitlines()[-1])["iteration"] == 1
    assert f"skipping checkpoint {newest}" in result.stderr

    oldest = os.path.join(checkpoints, "ckpt_00000001", "learner.msgpack")
    open(oldest, "wb").close()
    result = launch("evaluate", f"--workdir={workdir}", "--episodes=2")
    assert result.returncode == 2
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("launch.evaluate: error: no checkpoint in ") and oldest in last
    assert "Traceback" not in result.stderr
