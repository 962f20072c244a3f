"""The T-DRL agents through launch.run: perception, pose prior, pose reward, DAPG demonstrations."""

import pytest
import dataclasses
import json
import os
import re

import imageio.v3 as iio
import numpy as np

from tdrl_suite.experiments import config as config_lib, metrics, video
from tests.launch.conftest import launch

ARGS = ["--task=relocate_apple", "--agent=tdrl_dapg", "--config.num_demonstrations=2",
        "--config.demonstration_noise=0.02", "--config.bc_epochs=3", "--num_iterations=1",
        "--num_episodes=2", "--horizon=20", "--eval_every=1", "--eval_episodes=1", "--video_every=1"]


@pytest.mark.slow  # ~35 s: records demonstrations, clones and trains.
def test_tdrl_dapg_trains_on_the_pose_reward_from_recorded_demonstrations(tmp_path):
    workdir = str(tmp_path / "run")
    result = launch("run", *ARGS, f"--workdir={workdir}")
    assert result.returncode == 0, result.stderr[-3000:]
    run_config, agent_config = config_lib.load_config(workdir)
    assert run_config.reward == "pose" and agent_config["num_demonstrations"] == 2
    assert agent_config["demonstration_noise"] == 0.02 and agent_config["bc_epochs"] == 3
    with np.load(os.path.join(workdir, "demonstrations.npz")) as demos:
        # Two scripted episodes of 20 steps; observations carry the 22 predicted pose angles,
        # then the expert's grasp plan: (cos, sin) of its hand yaw and of its grasp's offset.
        assert demos["observations"].shape == (40, 83 + 22 + 4) and demos["actions"].shape == (40, 30)
        assert np.all(np.isfinite(demos["observations"][:, -26:-4]))
        plan = demos["observations"][:, -4:]
        np.testing.assert_allclose(plan[:, 0::2] ** 2 + plan[:, 1::2] ** 2, 1.0, atol=1e-5)
    frames = iio.imread(os.path.join(workdir, "videos", "iteration_00000001.mp4"))
    assert frames.shape == (1 + 20 // 4, 240, 320, 3)
    # The predicted-pose inset (top right) after the first frame: white target ticks.
    assert frames[1:, :video.INSET_MARGIN + video.INSET_HEIGHT, -100:].max() > 200
    clone, row = metrics.read_metrics(os.path.join(workdir, metrics.METRICS_FILE))
    # Row 0 is the behaviour clone's evaluation, before any update.
    assert clone["iteration"] == 0 and clone["total_steps"] == 0 and clone["kl"] is None
    assert clone["eval_success_rate"] == 0.0 and np.isfinite(clone["eval_return_mean"])
    assert "behaviour clone: eval success" in result.stdout
    assert "eval success 0.0% over 1 held-out episodes after iteration 1" in result.stdout.splitlines()[-1]
    assert np.isfinite(row["episode_return_mean"]) and row["eval_success_rate"] == 0.0

    evaluated = launch("evaluate", f"--workdir={workdir}", "--episodes=2")
    assert evaluated.returncode == 0, evaluated.stderr[-3000:]
    assert json.loads(evaluated.stdout.strip().splitlines()[-1])["episodes"] == 2


def test_each_agent_starts_from_its_named_recipe_at_the_run_budget():
    from tdrl_suite.agents import npg

    def npg_config(agent, **kwargs):
        return config_lib.ExperimentConfig(
            task="relocate_apple", agent=agent, seed=0, num_iterations=1, num_episodes=2, horizon=20,
            reward="pose", **kwargs).npg

    dapg = npg_config("tdrl_dapg")
    assert (dapg.num_demonstrations, dapg.demonstration_noise) == (1000, 0.02)
    assert dapg.policy_hidden_sizes == (256, 256) and dapg.bc_cosine_decay and dapg.observe_expert_plan
    assert (dapg.bc_epochs, dapg.init_log_std, dapg.min_log_std) == (30, -4.0, -5.0)
    assert dapg == dataclasses.replace(npg.DART_DAPG, num_trajectories=2, max_episode_steps=20)
    # From scratch, T-DRL keeps the exploring initial std.
    assert npg_config("tdrl").init_log_std == 0.0 and npg_config("tdrl").num_demonstrations == 0
    custom = dataclasses.replace(npg.DART_DAPG, num_trajectories=2, max_episode_steps=20, bc_epochs=5)
    assert npg_config("tdrl_dapg", npg=custom).bc_epochs == 5


def test_config_flags_reach_every_field_are_recorded_and_misspellings_are_refused(tmp_path):
    from tdrl_suite.agents import npg

    helpfull = launch("run", "--helpfull").stdout
    # Boolean fields are listed as --[no]config.<field>.
    assert set(re.findall(r"--(?:\[no\])?config\.(\w+):", helpfull)) == {
        f.name for f in dataclasses.fields(npg.NPGConfig)}
    workdir = str(tmp_path / "run")
    result = launch("run", "--task=dmc:cartpole-balance", "--num_iterations=1", "--num_episodes=2",
                    "--horizon=20", "--eval_every=0", "--video_every=0",
                    "--config.normalized_step_size=0.02", "--config.policy_hidden_sizes=16,8",
                    "--config.demo_weight_decay=0.5", "--noconfig.scale_value_targets",
                    f"--workdir={workdir}")
    assert result.returncode == 0, result.stderr[-3000:]
    run_config, agent_config = config_lib.load_config(workdir)
    assert agent_config["normalized_step_size"] == 0.02 and agent_config["policy_hidden_sizes"] == [16, 8]
    assert run_config.npg.policy_hidden_sizes == (16, 8) and run_config.npg.num_trajectories == 2
    assert run_config.npg == dataclasses.replace(
        npg.DMC_NPG, num_trajectories=2, max_episode_steps=20, normalized_step_size=0.02,
        policy_hidden_sizes=(16, 8), demo_weight_decay=0.5, scale_value_targets=False)
    # A flagfile reaches the same fields; a setting that differs from the saved run is refused.
    flagfile = tmp_path / "flags.txt"
    flagfile.write_text("--config.normalized_step_size=0.03\n")
    refused = launch("run", "--task=dmc:cartpole-balance", "--num_iterations=1", "--num_episodes=2",
                     "--horizon=20", f"--flagfile={flagfile}", "--config.policy_hidden_sizes=16,8",
                     "--config.demo_weight_decay=0.5", "--noconfig.scale_value_targets",
                     f"--workdir={workdir}")
    assert refused.returncode == 2 and "agent.normalized_step_size: 0.02 -> 0.03" in refused.stderr
    misspelt = launch("run", "--task=dmc:cartpole-balance", "--config.normalised_step_size=0.1")
    assert misspelt.returncode == 2
    (line,) = misspelt.stderr.strip().splitlines()
    assert line.startswith("launch.run: error: unknown config field 'normalised_step_size'; valid fields: ")
    assert "normalized_step_size" in line and "bc_epochs" in line
