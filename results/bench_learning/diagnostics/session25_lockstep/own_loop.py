"""Experiment: the lockstep's NPG learner in this repository's own collection loop.

``lockstep.py --drive=ours --init=ours`` trains this repository's closest copy of TRPO
(``lockstep.CLOSEST_COPY``, value inputs without time features) from its own initial
weights, collecting through sb3's policy object and evaluating with sb3's ``predict``.
This runs the same learner from the same seed through session 16's ``npg_rollout.py``
loop instead (``NPGActor``'s NumPy forward pass, ``TrajectoryAdder``, 2,048-step rollouts
across episode ends), and evaluates the final policy on the same ten episodes that
``bench/trpo_reference.py`` gives TRPO of that seed. Same seed, same initial weights, same
environment and noise streams: what is left to differ is floating-point detail.

    PYTHONPATH=. .venv-bench/bin/python results/bench_learning/diagnostics/session25_lockstep/own_loop.py SEED OUT
"""

import dataclasses
import json
import os
import runpy
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import lockstep  # noqa: E402  (also puts bench/ on the path: trpo_reference)

import jax  # noqa: E402
import numpy as np  # noqa: E402
import trpo_reference as ref  # noqa: E402
from tdrl_suite.agents.npg import acting, learning  # noqa: E402
from tdrl_suite.agents.npg import config as config_lib  # noqa: E402

seed, out = int(sys.argv[1]), sys.argv[2]
lockstep._drop_time_features()
updates = []  # Each update's KL, to set beside the lockstep's "ours_kl".
_step = learning.NPGLearner.step


def _recording_step(self, batch):
    metrics = _step(self, batch)
    updates.append({"kl": metrics["kl"], "value_explained_variance": metrics["value_explained_variance"]})
    return metrics


class DeterministicPolicy:
    """The policy's mean, clipped, behind sb3's ``predict`` (what ``ref.evaluate`` calls)."""

    def __init__(self, params):
        self._params = jax.tree.map(np.asarray, params)

    def predict(self, observation, deterministic=True):
        mean, _ = acting.policy_forward(self._params, observation.astype(np.float32))
        return np.clip(mean, -1.0, 1.0), None


learning.NPGLearner.step = _recording_step
# npg_rollout.py starts from DMC_NPG: pass it the fields where the closest copy differs.
overrides = [f"{field.name}={getattr(lockstep.CLOSEST_COPY, field.name)}"
             for field in dataclasses.fields(config_lib.NPGConfig)
             if getattr(lockstep.CLOSEST_COPY, field.name) != getattr(config_lib.DMC_NPG, field.name)
             and field.name != "max_episode_steps"]
sys.argv = ["npg_rollout.py", "cheetah-run", str(seed), "2048", out, *overrides]
scope = runpy.run_path(os.path.join(HERE, "../session16_rollout_layout/npg_rollout.py"), run_name="__main__")

policy = DeterministicPolicy(scope["learner"].get_variables(["policy"])[0])
result = json.load(open(out))
result["final_return_trpo_episodes"] = ref.evaluate(policy, "cheetah", "run", seed, episodes=10)
result["updates"] = updates
with open(out, "w") as f:
    json.dump(result, f)
print(json.dumps({"final_return_own_episodes": result["final_return"],
                  "final_return_trpo_episodes": result["final_return_trpo_episodes"]}))
