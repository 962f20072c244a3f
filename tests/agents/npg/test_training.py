"""NPG's training loop: it learns a dm_control suite task close to its maximum return, far
above fixed policies, and logs the means of the episodes' reports per iteration."""

import types

import numpy as np
import pytest

from tdrl_suite.agents import environment_loop, workers
from tdrl_suite.agents.npg import NPGConfig, builder, train

FACTORY = workers.SuiteEnvironmentFactory("cartpole", "balance", time_limit=2.0)  # 200 steps


def _random_policy_return(seeds):
    environment = FACTORY(0)
    spec = environment.action_spec()
    returns = []
    for seed in seeds:
        environment_loop.reseed_environment(environment, seed)
        rng = np.random.default_rng(seed)
        timestep, total = environment.reset(), 0.0
        while not timestep.last():
            timestep = environment.step(rng.uniform(spec.minimum, spec.maximum))
            total += timestep.reward
        returns.append(total)
    return float(np.mean(returns)), float(np.std(returns))


# The bar for NPG's last two iterations (the return's maximum is 200). Measured on these
# settings: seeds 0, 1, 2 reach 194.6, 195.7, 197.4; holding the action at zero gives
# 137 +- 10 per episode and uniform random actions 119 +- 16: a learner that only found
# "hold still" stays far below the bar.
LEARNED_RETURN = 185.0


@pytest.mark.slow  # ~35 s: trains cartpole-balance to near its maximum return.
def test_npg_balances_cartpole_close_to_the_maximum_return():
    config = NPGConfig(num_trajectories=20, max_episode_steps=200)
    learner, history = train(FACTORY, config, num_iterations=20, seed=0)
    random_mean, random_std = _random_policy_return(environment_loop.episode_seeds(0, 99, 20))
    final = np.mean([m["episode_return_mean"] for m in history[-2:]])
    assert final > LEARNED_RETURN, (final, [m["episode_return_mean"] for m in history])
    assert history[0]["episode_return_mean"] < random_mean + random_std
    assert learner.version == 20
    assert all(m["policy_accepted"] for m in history[:3])


def test_iteration_metrics_average_the_reports_every_episode_has():
    episodes = [types.SimpleNamespace(extras={"success": np.bool_(s), "lifted": np.bool_(l),
                                              "max_lift": np.asarray(m)})
                for s, l, m in ((True, True, 0.2), (False, True, 0.1), (False, False, 0.0))]
    assert builder.episode_report_means(episodes) == pytest.approx(
        {"success_rate": 1 / 3, "lifted_rate": 2 / 3, "mean_max_lift": 0.1})
    del episodes[0].extras["lifted"]  # A report that one episode lacks is left out.
    assert set(builder.episode_report_means(episodes)) == {"success_rate", "mean_max_lift"}
    assert builder.episode_report_means([types.SimpleNamespace(extras={})]) == {}
