"""DART demonstrations make behaviour cloning work on a Relocate task (slow: about a minute)."""

import pytest

from tdrl_suite.agents import npg
from tdrl_suite.experiments import agent_setup, environments, evaluation
from tdrl_suite.experiments import config as config_lib
from tdrl_suite.expert import demos


@pytest.mark.slow
def test_cloning_dart_demonstrations_succeeds_on_relocate_apple():
    run_config = config_lib.ExperimentConfig(
        task="relocate_apple", agent="tdrl_dapg", seed=0, num_iterations=1, num_episodes=1,
        horizon=200, reward="pose")  # The recipe's clone: 30 epochs (100 demonstrations here).
    setup = agent_setup.make_agent(run_config)
    factory = environments.make_environment_factory("relocate_apple", "pose", 200)
    demonstrations, _ = npg.record_demonstrations(
        factory, demos.ScriptedPolicy, agent_setup.demonstration_seeds(0, 100),
        setup.conditioner_factory, action_noise=0.02)
    builder = npg.NPGBuilder(setup.npg_config)
    learner = builder.make_learner(
        builder.make_networks(*npg.policy_sizes(factory(0), setup.conditioner_factory)), 0,
        demonstrations)
    seeds = evaluation.evaluation_seeds(0, 50, set(agent_setup.demonstration_seeds(0, 1000)), stream=7)
    results, _ = evaluation.PolicyEvaluator(factory, setup.conditioner_factory)(
        learner.get_variables(["policy"])[0], seeds)
    # Measured on these seeds: 0.90 with the 256-256, cosine-decayed recipe of commit c93a878;
    # 0.86 with the former 64-64 one (BC seeds 1, 2: 0.54, 0.86), which cloned 100 plain
    # demonstrations (demonstration_noise=0) to 0.24 (0.28, 0.18).
    assert evaluation.summarize(results)["success_rate"] >= 0.6
