"""experiments.config.make_config: what launch.run's flags become."""

import dataclasses

import pytest

from tdrl_suite.agents import npg
from tdrl_suite.experiments import config as config_lib

UNSET = dict.fromkeys(config_lib.PRESET_VALUES["quick"])


def test_unset_settings_take_the_presets_and_the_agents_defaults():
    config = config_lib.make_config("relocate_apple", None, 0, "quick", None, UNSET, {})
    # The quick preset's 1.5 M steps: 200 k of demonstrations, then 67 iterations of 96 x 200.
    assert (config.agent, config.reward, config.num_iterations) == ("tdrl_dapg", "pose", 67)
    assert config.npg == dataclasses.replace(npg.RECIPES["tdrl_dapg"], num_trajectories=96,
                                             max_episode_steps=200)
    scratch = config_lib.make_config("relocate_apple", "tdrl", 0, "quick", None, UNSET, {})
    assert scratch.num_iterations == 1_500_000 // (96 * 200)
    dmc = config_lib.make_config("dmc:cartpole-balance", None, 0, "paper", None, UNSET, {})
    assert (dmc.agent, dmc.reward, dmc.horizon) == ("npg", None, 1000)


def test_dm_control_tasks_default_to_the_suite_time_limit_and_their_own_npg_recipe():
    quick = config_lib.make_config("dmc:walker-walk", None, 0, "quick", None, UNSET, {})
    assert (quick.agent, quick.horizon, quick.num_episodes) == ("npg", 1000, 2)
    assert quick.num_iterations == 300_000 // 2000
    assert quick.npg == dataclasses.replace(npg.DMC_NPG, num_trajectories=2, max_episode_steps=1000)
    assert quick.npg != dataclasses.replace(npg.PAPER_NPG, num_trajectories=2, max_episode_steps=1000)
    # Relocate keeps the paper's NPG and the Relocate budget; the paper preset keeps its batches.
    relocate = config_lib.make_config("relocate_apple", "npg", 0, "quick", None, UNSET, {})
    assert relocate.npg == dataclasses.replace(npg.PAPER_NPG, num_trajectories=96, max_episode_steps=200)
    paper = config_lib.make_config("dmc:walker-walk", None, 0, "paper", None, UNSET, {})
    assert (paper.num_episodes, paper.num_iterations) == (200, 5000)


def test_learner_settings_set_the_budget_and_lists_become_tuples():
    config = config_lib.make_config("relocate_apple", "npg", 0, "quick", None, UNSET,
                                    {"num_trajectories": 6, "policy_hidden_sizes": ["8", "8"]})
    assert config.num_episodes == 6 and config.npg.policy_hidden_sizes == (8, 8)
    with pytest.raises(config_lib.UsageError, match="takes comma-separated integers"):
        config_lib.make_config("relocate_apple", "npg", 0, "quick", None, UNSET,
                               {"policy_hidden_sizes": ["a"]})


def test_env_steps_leave_room_for_the_demonstrations():
    env_steps = 10 * 200 + 3 * 96 * 200 + 5  # 10 demonstrations, 3 iterations, a remainder.
    config = config_lib.make_config("relocate_apple", "tdrl_dapg", 0, "quick", None,
                                    dict(UNSET, env_steps=env_steps), {"num_demonstrations": 10})
    assert config.num_iterations == 3


def test_either_spelling_of_the_budget_replaces_the_presets_but_not_both():
    quick = config_lib.make_config("relocate_apple", "npg", 0, "quick", None,
                                   dict(UNSET, num_iterations=7), {})
    assert quick.num_iterations == 7
    paper = config_lib.make_config("relocate_apple", "npg", 0, "paper", None,
                                   dict(UNSET, env_steps=3 * 200 * 1000), {})
    assert paper.num_iterations == 3
    with pytest.raises(config_lib.UsageError, match="both set the budget"):
        config_lib.make_config("relocate_apple", "npg", 0, "quick", None,
                               dict(UNSET, num_iterations=7, env_steps=10_000), {})
    with pytest.raises(config_lib.UsageError, match=r"unknown budget settings \['iterations'\]"):
        config_lib.make_config("relocate_apple", "npg", 0, "quick", None, {"iterations": 7}, {})


def test_a_runs_variant_names_its_agent_and_the_settings_that_differ_from_the_agents():
    def variant(agent, reward=None, **settings):
        return config_lib.make_config("relocate_apple", agent, 2, "quick", reward, UNSET, {},
                                      **settings).run_name()

    assert variant("tdrl_dapg") == "relocate_apple_tdrl_dapg_2"
    assert variant("tdrl_dapg", "pose") == "relocate_apple_tdrl_dapg_2"
    assert variant("tdrl_dapg", "dense") == "relocate_apple_tdrl_dapg_dense_2"
    assert variant("tdrl_dapg", pose_prior="mean_pose") == "relocate_apple_tdrl_dapg_mean_pose_2"
    assert variant("tdrl", "sparse", pose_prior="mean_pose") == "relocate_apple_tdrl_sparse_mean_pose_2"
    assert variant("npg") == "relocate_apple_npg_2"
    assert variant("npg", "dense") == "relocate_apple_npg_dense_2"
    for name, (agent, settings) in config_lib.VARIANTS.items():
        reward = settings.get("reward")
        others = {k: v for k, v in settings.items() if k != "reward"}
        assert variant(agent, reward, **others) == f"relocate_apple_{name}_2"
    with pytest.raises(config_lib.UsageError, match="unknown pose prior 'median'; valid pose priors: "
                                                     "transformer, mean_pose"):
        variant("tdrl", pose_prior="median")
    with pytest.raises(config_lib.UsageError, match="agent 'npg' has no pose prior"):
        variant("npg", pose_prior="mean_pose")


def test_a_saved_config_without_a_newer_setting_reads_it_as_the_default():
    run = config_lib.make_config("dmc:cartpole-swingup", "npg", 0, "quick", None, UNSET, {})
    saved_agent = config_lib.agent_config_dict(run)
    del saved_agent["weight_init"]  # A config.json written before the setting existed.
    older = (run, saved_agent)
    assert config_lib.config_differences(older, (run, config_lib.agent_config_dict(run))) == []
    orthogonal = config_lib.make_config("dmc:cartpole-swingup", "npg", 0, "quick", None, UNSET,
                                        {"weight_init": "orthogonal"})
    assert config_lib.config_differences(older, (orthogonal, config_lib.agent_config_dict(orthogonal))) == [
        "agent.weight_init: 'lecun_normal' -> 'orthogonal'"]
