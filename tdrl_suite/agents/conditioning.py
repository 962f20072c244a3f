"""Episode conditioners beside T-DRL's pose: the scripted expert's grasp plan, and concatenation.

A demonstrating expert that chooses between grasps from the object's pose at reset makes its
actions a discontinuous function of that pose: a clone that must learn the switch averages
the two grasps in a window around it and misses both (results/README.md, session 6).
`ExpertPlanConditioner` hands the policy that choice as per-episode features instead, so the
expert's action becomes a smooth function of what the policy observes.
"""

import dataclasses
from collections.abc import Sequence

import numpy as np

from tdrl_suite.agents import interfaces


class ExpertPlanConditioner(interfaces.EpisodeConditioner):
    """Features (cos, sin) of the expert's hand yaw and of its grasp's yaw offset.

    The plan is `expert.demos.plan_grasp`'s, the one `ScriptedPolicy` follows from the
    same state; the offset (0 for a round object's grasp) tells the object's grasps apart.
    The class itself is the picklable ``environment -> conditioner`` factory.
    """

    feature_size = 4

    def __init__(self, environment):
        from tdrl_suite.expert import demos, placement

        self._demos = demos
        self._environment = environment
        self._ik = placement.ArmIK(environment.physics, environment.task.hand)

    def __call__(self, timestep, rng):
        del timestep, rng
        environment = self._environment
        plan = self._demos.plan_grasp(environment.physics, environment.task, self._ik)
        offset = plan.grasp.yaw_offset or 0.0
        features = np.array([np.cos(plan.yaw), np.sin(plan.yaw), np.cos(offset), np.sin(offset)],
                            np.float32)
        return features, {"expert_plan": features}


class ConcatenatedConditioner(interfaces.EpisodeConditioner):
    """Runs conditioners in order; their features are concatenated, their extras merged."""

    def __init__(self, conditioners: Sequence[interfaces.EpisodeConditioner]):
        self._conditioners = tuple(conditioners)
        self.feature_size = sum(c.feature_size for c in self._conditioners)

    def __call__(self, timestep, rng):
        features, extras = [], {}
        for conditioner in self._conditioners:
            part, part_extras = conditioner(timestep, rng)
            clash = sorted(set(part_extras) & set(extras))
            if clash:
                raise ValueError(f"conditioners log the same extras {clash}")
            features.append(np.asarray(part, np.float32).ravel())
            extras.update(part_extras)
        return np.concatenate(features), extras


@dataclasses.dataclass(frozen=True)
class ConcatenatedConditionerFactory:
    """Picklable ``environment -> ConcatenatedConditioner`` over the factories' conditioners."""

    factories: tuple

    def __call__(self, environment) -> ConcatenatedConditioner:
        return ConcatenatedConditioner([factory(environment) for factory in self.factories])
