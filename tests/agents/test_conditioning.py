"""The scripted expert's grasp plan as per-episode features, and conditioners in sequence."""

import numpy as np
import pytest

from tdrl_suite import tasks
from tdrl_suite.agents import EpisodeConditioner, conditioning, reseed_environment
from tdrl_suite.expert import demos


def test_expert_plan_features_are_the_grasp_the_expert_then_executes():
    env = tasks.load("relocate_banana", seed=0)
    conditioner = conditioning.ExpertPlanConditioner(env)
    expert = demos.ScriptedPolicy(env)
    offsets = set()
    for seed in range(6):
        reseed_environment(env, seed)
        timestep = env.reset()
        features, extras = conditioner(timestep, np.random.default_rng(seed))
        expert.reset(timestep)
        yaw, offset = expert.plan.yaw, expert.plan.grasp.yaw_offset
        np.testing.assert_allclose(features, [np.cos(yaw), np.sin(yaw), np.cos(offset), np.sin(offset)],
                                   atol=1e-6)
        np.testing.assert_array_equal(extras["expert_plan"], features)
        offsets.add(round(float(offset), 6))
    # The banana has two grasps and the expert switches between them by the object's yaw.
    assert offsets == {0.0, round(np.pi / 2, 6)}


class _Constant(EpisodeConditioner):
    def __init__(self, values, key):
        self.feature_size, self._values, self._key = len(values), np.asarray(values, np.float32), key

    def __call__(self, timestep, rng):
        return self._values, {self._key: self._values}


def test_concatenated_conditioner_joins_features_in_order_and_refuses_clashing_extras():
    joined = conditioning.ConcatenatedConditioner([_Constant([1.0, 2.0], "a"), _Constant([3.0], "b")])
    features, extras = joined(None, None)
    assert joined.feature_size == 3
    np.testing.assert_array_equal(features, [1.0, 2.0, 3.0])
    assert set(extras) == {"a", "b"}
    clashing = conditioning.ConcatenatedConditioner([_Constant([1.0], "a"), _Constant([2.0], "a")])
    with pytest.raises(ValueError, match=r"conditioners log the same extras \['a'\]"):
        clashing(None, None)
