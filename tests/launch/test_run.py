"""launch.run end to end in real subprocesses: artefacts, resume, kill -9, bad flags."""

import glob
import json
import os
import shutil
import signal
import struct
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest
from tensorboardX.proto import event_pb2

from tdrl_suite.experiments import checkpointing, config as config_lib, metrics
from tests.launch.conftest import REPO_ROOT, TINY_OVERRIDES, launch, tiny_run_args


def read_scalars(directory: str) -> dict:
    """{tag: {step: value}} from the TFRecord event files in ``directory``."""
    scalars = {}
    for path in sorted(glob.glob(os.path.join(directory, "events.out.tfevents.*"))):
        with open(path, "rb") as f:
            data = f.read()
        offset = 0
        while offset < len(data):
            (length,) = struct.unpack("<Q", data[offset:offset + 8])
            event = event_pb2.Event.FromString(data[offset + 12:offset + 12 + length])
            offset += 12 + length + 4
            for value in event.summary.value:
                scalars.setdefault(value.tag, {})[event.step] = value.simple_value
    return scalars


def test_tiny_run_leaves_checkpoint_metrics_events_config_and_video(tiny_run):
    workdir, result = tiny_run
    assert "iter 2/2" in result.stdout and "steps/s" in result.stdout and "eta" in result.stdout

    manager = checkpointing.CheckpointManager(os.path.join(workdir, "checkpoints"))
    assert manager.iterations() == [1, 2]
    with open(os.path.join(manager.path(2), checkpointing.STATE_FILE)) as f:
        assert json.load(f)["total_steps"] == 2 * 4 * 20
    assert os.path.getsize(os.path.join(manager.path(2), checkpointing.LEARNER_FILE)) > 1000

    rows = metrics.read_metrics(os.path.join(workdir, metrics.METRICS_FILE))
    assert [row["iteration"] for row in rows] == [1, 2]
    assert [row["total_steps"] for row in rows] == [80, 160]
    assert all(np.isfinite(row["kl"]) and row["eval_success_rate"] == 0.0 for row in rows)
    assert all(row["success_rate"] == 0.0 for row in rows)  # Training episodes' own metric.
    assert all(row["lifted_rate"] is not None and row["mean_max_lift"] >= 0.0 for row in rows)

    scalars = read_scalars(os.path.join(workdir, metrics.TENSORBOARD_DIR))
    assert set(scalars["kl"]) == {1, 2}
    assert scalars["episode_return_mean"][2] == pytest.approx(rows[1]["episode_return_mean"], rel=1e-5)

    run_config, agent_config = config_lib.load_config(workdir)
    assert run_config.task == "relocate_camera" and run_config.reward == "sparse"
    assert run_config.num_episodes == TINY_OVERRIDES["num_episodes"]
    assert agent_config["num_trajectories"] == 4 and agent_config["max_episode_steps"] == 20

    # video_every=2: one evaluation episode at iteration 2, a frame at reset and every 4 steps.
    assert sorted(os.listdir(os.path.join(workdir, "videos"))) == ["iteration_00000002.mp4"]
    frames = iio.imread(os.path.join(workdir, "videos", "iteration_00000002.mp4"))
    assert frames.shape == (1 + 20 // 4, 240, 320, 3)
    assert frames.std() > 10  # A rendered scene, not a blank image.


def test_same_command_on_a_finished_run_finds_it_complete_and_trains_nothing(tiny_run):
    workdir, _ = tiny_run
    metrics_path = os.path.join(workdir, metrics.METRICS_FILE)
    with open(metrics_path) as f:
        before = f.read()
    result = launch("run", *tiny_run_args(), f"--workdir={workdir}")
    assert result.returncode == 0, result.stderr[-3000:]
    assert "is complete: iteration 2 of 2" in result.stdout
    assert "iter 1/" not in result.stdout
    with open(metrics_path) as f:
        assert f.read() == before


def test_a_finished_run_whose_newest_checkpoint_is_corrupt_resumes_from_the_one_before(
        tiny_run, tmp_path):
    workdir = str(tmp_path / "run")
    shutil.copytree(tiny_run[0], workdir)
    newest = os.path.join(workdir, "checkpoints", "ckpt_00000002", "learner.msgpack")
    open(newest, "wb").close()
    result = launch("run", *tiny_run_args(), f"--workdir={workdir}")
    assert result.returncode == 0, result.stderr[-3000:]
    assert f"skipping checkpoint {newest}" in result.stderr
    assert "from the checkpoint of iteration 1" in result.stdout
    assert [row["iteration"] for row in _rows(workdir)] == [1, 2]


# --env_steps=2450 buys the 12 whole iterations of 4 x 50 steps that fit.
DMC_ARGS = ["--task=dmc:cartpole-balance", "--agent=npg", "--env_steps=2450", "--num_episodes=4",
            "--horizon=50", "--checkpoint_every=2", "--eval_every=0", "--video_every=0"]


def _rows(workdir):
    return metrics.read_metrics(os.path.join(workdir, metrics.METRICS_FILE))


@pytest.mark.slow  # About 33 s (four launches); the corrupt-checkpoint test resumes in the default suite.
def test_killed_run_resumes_from_its_last_checkpoint_and_matches_an_uninterrupted_run(tmp_path):
    killed = str(tmp_path / "killed")
    process = subprocess.Popen(
        [sys.executable, "-m", "launch.run", *DMC_ARGS, f"--workdir={killed}"], cwd=REPO_ROOT,
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        for line in process.stdout:
            if line.startswith("iter  4/12"):  # Its checkpoint is written before the line.
                process.send_signal(signal.SIGKILL)
                break
    finally:
        process.kill()
        process.wait(timeout=60)
    assert process.returncode == -signal.SIGKILL
    last_checkpoint = checkpointing.CheckpointManager(os.path.join(killed, "checkpoints")).iterations()[-1]
    assert 4 <= last_checkpoint < 12

    resumed = launch("run", *DMC_ARGS, f"--workdir={killed}")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert f"from the checkpoint of iteration {last_checkpoint}" in resumed.stdout
    assert f"iter {last_checkpoint + 1:2d}/12" in resumed.stdout
    assert f"iter {last_checkpoint:2d}/12" not in resumed.stdout

    # The uninterrupted reference run goes into a workdir holding another run's config:
    # refused, then replaced with --overwrite.
    reference = str(tmp_path / "reference")
    other = config_lib.ExperimentConfig(task="dmc:cartpole-balance", agent="npg", seed=5,
                                 num_iterations=12, num_episodes=4, horizon=50, reward=None)
    config_lib.save_config(reference, other)
    refused = launch("run", *DMC_ARGS, f"--workdir={reference}")
    assert refused.returncode == 2
    assert "holds a run with a different config (seed: 5 -> 0); pass --overwrite" in refused.stderr
    assert config_lib.load_config(reference)[0].seed == 5
    uninterrupted = launch("run", *DMC_ARGS, f"--workdir={reference}", "--overwrite")
    assert uninterrupted.returncode == 0, uninterrupted.stderr[-3000:]
    assert config_lib.load_config(reference)[0].seed == 0
    rows, reference_rows = _rows(killed), _rows(reference)
    assert [row["iteration"] for row in rows] == list(range(1, 13))
    # Same parameters, optimizer and RNG state after the resume: the same learning curve.
    for name in ("episode_return_mean", "kl", "value_loss_after", "total_steps"):
        np.testing.assert_allclose([r[name] for r in rows], [r[name] for r in reference_rows],
                                   rtol=1e-5, err_msg=name)


BAD_FLAGS = [
    (["--task=relocate_mug"], "unknown task 'relocate_mug'; valid tasks: relocate_apple"),
    (["--task=dmc:cartpole-juggle"], "unknown dm_control task 'dmc:cartpole-juggle'; valid ones:"),
    ([], "--task is required; valid tasks: relocate_apple"),
    (["--task=relocate_camera", "--agent=ppo"], "unknown agent 'ppo'; valid agents: tdrl, npg, tdrl_dapg"),
    (["--task=dmc:cartpole-balance", "--agent=tdrl"], "agent 'tdrl' perceives a Relocate object"),
    (["--task=dmc:cartpole-balance", "--config.observe_expert_plan"],
     "--config.observe_expert_plan needs a Relocate task's scripted expert"),
    (["--task=relocate_camera", "--agent=tdrl_dapg", "--config.num_demonstrations=0"],
     "--config.num_demonstrations must be at least 1 for agent 'tdrl_dapg', got 0"),
    (["--task=relocate_camera", "--agent=tdrl", "--config.num_demonstrations=5"],
     "agent 'tdrl' learns without demonstrations"),
    (["--task=relocate_camera", "--agent=tdrl_dapg", "--config.demonstration_noise=-0.1"],
     "NPGConfig.demonstration_noise must be >= 0, got -0.1"),
    (["--task=relocate_camera", "--config.value_epochs=0"], "NPGConfig.value_epochs must be positive, got 0"),
    (["--task=relocate_camera", "--config.policy_hidden_sizes=64,wide"],
     "--config.policy_hidden_sizes takes comma-separated integers"),
    (["--task=relocate_camera", "--num_episodes=8", "--config.num_trajectories=16"],
     "--num_episodes=8 and --config.num_trajectories=16 disagree"),
    (["--task=relocate_camera", "--num_episodes=-4"], "--num_episodes must be at least 1, got -4"),
    (["--task=relocate_camera", "--num_iterations=0"], "--num_iterations must be at least 1, got 0"),
    (["--task=relocate_camera", "--env_steps=9000", "--num_iterations=3"],
     "--env_steps and --num_iterations both set the budget; give one"),
    (["--task=relocate_camera", "--env_steps=50000"],
     "--env_steps=50000 leaves no iteration: the demonstrations take"),
    (["--task=relocate_camera", "--horizon=-1"], "--horizon must be at least 1, got -1"),
    (["--task=relocate_camera", "--seed=-3"], "--seed must not be negative, got -3"),
    (["--task=relocate_camera", "--eval_episodes=-1"], "--eval_episodes must not be negative"),
    (["--task=relocate_camera", "--backend=mpi"], "unknown backend 'mpi'; valid backends: local"),
    (["--task=relocate_camera", "--num_actors=2"], "--backend=local runs one actor"),
    (["--task=relocate_camera", "--reward=shaped"], "unknown reward 'shaped'; valid rewards: dense"),
    (["--task=dmc:cartpole-balance", "--reward=dense"], "--reward does not apply to dm_control"),
    (["--task=relocate_camera", "--agent=npg", "--reward=pose"], "--reward=pose needs a per-episode"),
    (["--task=relocate_camera", "--preset=huge"], "unknown preset 'huge'; valid presets: quick, paper"),
]


@pytest.mark.parametrize("args,message", BAD_FLAGS, ids=[m.split(";")[0][:40] for _, m in BAD_FLAGS])
def test_bad_flags_exit_nonzero_with_a_one_line_reason(tmp_path, args, message):
    result = launch("run", *args, f"--workdir={tmp_path / 'run'}")
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and errors[0].startswith("launch.run: error: "), result.stderr
    assert message in errors[0]
    assert not os.path.exists(tmp_path / "run")


def test_flagfile_is_read(tmp_path):
    flagfile = tmp_path / "run.flags"
    flagfile.write_text("--task=relocate_camera\n--num_episodes=-2\n")
    result = launch("run", f"--flagfile={flagfile}", f"--workdir={tmp_path / 'run'}")
    assert result.returncode == 2 and "--num_episodes must be at least 1, got -2" in result.stderr


DAPG_ARGS = ["--task=relocate_apple", "--agent=tdrl_dapg", "--config.num_demonstrations=2",
             "--config.bc_epochs=2",
             "--num_episodes=2", "--horizon=20", "--checkpoint_every=1", "--eval_every=0",
             "--video_every=0"]


@pytest.mark.slow  # About 50 s: three DAPG runs.
def test_tdrl_dapg_resumes_with_its_recorded_demonstrations_and_matches_an_uninterrupted_run(tmp_path):
    resumed, reference = str(tmp_path / "resumed"), str(tmp_path / "reference")
    first = launch("run", *DAPG_ARGS, "--num_iterations=1", f"--workdir={resumed}")
    assert first.returncode == 0, first.stderr[-3000:]
    demonstrations = os.path.join(resumed, "demonstrations.npz")
    with open(demonstrations, "rb") as f:
        recorded = f.read()
    os.utime(demonstrations, (0, 0))  # A re-recording would give it a new modification time.
    second = launch("run", *DAPG_ARGS, "--num_iterations=3", f"--workdir={resumed}")
    assert second.returncode == 0, second.stderr[-3000:]
    assert "from the checkpoint of iteration 1" in second.stdout
    assert "behaviour-cloned" in first.stdout and "behaviour-cloned" not in second.stdout
    assert os.path.getmtime(demonstrations) == 0
    with open(demonstrations, "rb") as f:
        assert f.read() == recorded
    uninterrupted = launch("run", *DAPG_ARGS, "--num_iterations=3", f"--workdir={reference}")
    assert uninterrupted.returncode == 0, uninterrupted.stderr[-3000:]
    rows, reference_rows = _rows(resumed), _rows(reference)
    assert [row["iteration"] for row in rows] == [1, 2, 3]
    for name in ("episode_return_mean", "kl", "value_loss_after"):
        np.testing.assert_allclose([r[name] for r in rows], [r[name] for r in reference_rows],
                                   rtol=1e-5, err_msg=name)


@pytest.mark.slow  # About 35 s: starts a Ray cluster.
def test_the_console_shows_the_run_and_the_plumbing_only_with_verbosity(tmp_path):
    args = ["--task=dmc:cartpole-balance", "--num_iterations=1", "--num_episodes=2", "--horizon=20",
            "--eval_every=0", "--video_every=0"]
    # With Ray, as a new user tried it: JAX's TPU probe, fork warnings and Ray's DEBUG lines.
    quiet = launch("run", *args, "--backend=ray", "--num_actors=1", f"--workdir={tmp_path / 'quiet'}")
    assert quiet.returncode == 0, quiet.stderr[-3000:]
    assert "iter 1/1" in quiet.stdout and quiet.stderr.strip() == "", quiet.stderr[-3000:]
    assert "DEBUG" not in quiet.stdout
    verbose = launch("run", *args, "--verbosity=0", f"--workdir={tmp_path / 'verbose'}")
    assert verbose.returncode == 0 and "Unable to initialize backend" in verbose.stderr
