"""The T-DRL agents through launch.run: perception, pose prior, pose reward, DAPG demonstrations."""

import json
import os

import imageio.v3 as iio
import numpy as np

from launch import config as config_lib, metrics, video
from tests.launch.conftest import launch

ARGS = ["--task=relocate_apple", "--agent=tdrl_dapg", "--num_demonstrations=2",
        "--demonstration_noise=0.02", "--bc_epochs=3", "--num_iterations=1",
        "--num_episodes=2", "--horizon=20", "--eval_every=1", "--eval_episodes=1", "--video_every=1"]


def test_tdrl_dapg_trains_on_the_pose_reward_from_recorded_demonstrations(tmp_path):
    workdir = str(tmp_path / "run")
    result = launch("run", *ARGS, f"--workdir={workdir}")
    assert result.returncode == 0, result.stderr[-3000:]
    run_config, agent_config = config_lib.load_config(workdir)
    assert run_config.reward == "pose" and agent_config["num_demonstrations"] == 2
    assert agent_config["demonstration_noise"] == 0.02 and agent_config["bc_epochs"] == 3
    with np.load(os.path.join(workdir, "demonstrations.npz")) as demos:
        # Two scripted episodes of 20 steps; observations carry the 22 predicted pose angles.
        assert demos["observations"].shape[0] == 40 and demos["actions"].shape == (40, 30)
        assert np.all(np.isfinite(demos["observations"][:, -22:]))
    frames = iio.imread(os.path.join(workdir, "videos", "iteration_00000001.mp4"))
    assert frames.shape == (1 + 20 // 4, 240, 320, 3)
    # The predicted-pose inset (top right) after the first frame: white target ticks.
    assert frames[1:, :video.INSET_MARGIN + video.INSET_HEIGHT, -100:].max() > 200
    (row,) = metrics.read_metrics(os.path.join(workdir, metrics.METRICS_FILE))
    assert np.isfinite(row["episode_return_mean"]) and row["eval_success_rate"] == 0.0

    evaluated = launch("evaluate", f"--workdir={workdir}", "--episodes=2")
    assert evaluated.returncode == 0, evaluated.stderr[-3000:]
    assert json.loads(evaluated.stdout.strip().splitlines()[-1])["episodes"] == 2


def test_tdrl_dapg_defaults_to_the_measured_demonstration_recipe():
    from launch import agents

    def setup(agent, **kwargs):
        return agents.make_agent(config_lib.RunConfig(
            task="relocate_apple", agent=agent, seed=0, num_iterations=1, num_episodes=2, horizon=20,
            reward="pose", **kwargs))

    dapg = setup("tdrl_dapg")
    assert (dapg.num_demonstrations, dapg.demonstration_noise) == (100, 0.02)
    assert (dapg.npg_config.bc_epochs, dapg.npg_config.init_log_std) == (30, -3.0)
    # From scratch, T-DRL keeps the exploring initial std; flags override both.
    assert setup("tdrl").npg_config.init_log_std == 0.0
    custom = setup("tdrl_dapg", bc_epochs=5, init_log_std=-1.0, demonstration_noise=0.0)
    assert (custom.npg_config.bc_epochs, custom.npg_config.init_log_std, custom.demonstration_noise) == (5, -1.0, 0.0)
